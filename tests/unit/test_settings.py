"""Settings: the work budgets that can change a verdict, their validation and their values."""

import math

import pytest

from apfcheck.errors import InvalidArgument
from apfcheck.settings import PROFILES, get_profile

#: The values the committed quick audit (reports/paper/) was computed with, when they were
#: module constants; the quick profile must keep them or that report changes.
COMMITTED_QUICK = {"max_boxes": 200_000, "max_undecided_boxes": 500, "arc_width": 0.01,
                   "region_max_boxes": 20_000, "lyapunov_max_boxes": 8_000,
                   "basin_flow_steps": 3000, "saddle_check_horizon": 400.0,
                   "max_sweep_seeds": 24, "witness_tries": 3, "replay_window": 50,
                   "liveness_jitters": 16}


def test_quick_keeps_the_committed_audit_budgets():
    quick = get_profile("quick")
    assert {k: getattr(quick, k) for k in COMMITTED_QUICK} == COMMITTED_QUICK


def test_no_profile_has_less_work_than_quick():
    for name in ("ci", "deep"):
        s = PROFILES[name]
        for k, v in COMMITTED_QUICK.items():
            if k not in ("arc_width", "replay_window", "saddle_check_horizon"):
                assert getattr(s, k) >= v, (name, k)
            else:  # what is checked, not how hard: the same in every profile
                assert getattr(s, k) == v, (name, k)


@pytest.mark.parametrize("field", ["max_boxes", "max_undecided_boxes", "region_max_boxes",
                                   "lyapunov_max_boxes", "basin_flow_steps", "max_sweep_seeds",
                                   "witness_tries", "liveness_jitters"])
@pytest.mark.parametrize("bad", [0, -1, 2.5, True, "10"])
def test_a_count_budget_must_be_a_positive_int(field, bad):
    with pytest.raises(InvalidArgument, match=rf"{field} must be an int >= 1, got "
                                              rf"{field}={bad!r}"):
        get_profile("quick").replace(**{field: bad})


def test_the_replay_window_may_be_zero_but_not_negative():
    assert get_profile("quick").replace(replay_window=0).replay_window == 0
    with pytest.raises(InvalidArgument, match=r"replay_window must be an int >= 0, got "
                                              r"replay_window=-1"):
        get_profile("quick").replace(replay_window=-1)


@pytest.mark.parametrize("field", ["arc_width", "saddle_check_horizon"])
@pytest.mark.parametrize("bad", [0.0, -0.5, math.inf, math.nan, True, "1"])
def test_a_width_or_horizon_must_be_positive_and_finite(field, bad):
    with pytest.raises(InvalidArgument, match=rf"{field} must be a positive finite number"):
        get_profile("quick").replace(**{field: bad})


def test_settings_stay_hashable_for_the_claims_caches():
    # The claims' analyses are cached per (scenario, settings): a changed budget is a new key.
    s = get_profile("ci").replace(max_boxes=10)
    assert s != get_profile("ci")
    assert {s: 1}[get_profile("ci").replace(max_boxes=10)] == 1
