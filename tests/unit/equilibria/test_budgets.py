"""The enumeration's and the basins' work budgets come from the Settings they are given, and a
budget that stops the work is named, with its value, where the verdict says why."""

import tomllib

import numpy as np
import pytest

from apfcheck.claims import Status, collect_claims, run_claims
from apfcheck.equilibria import basins as basins_module
from apfcheck.equilibria import find_critical_points
from apfcheck.equilibria.basins import basins
from apfcheck.errors import InvalidArgument
from apfcheck.scenario import dumps_scenario, load_scenario, parse
from apfcheck.settings import get_profile

QUICK = get_profile("quick")
ONE_TREE = {"name": "one-tree", "trees": [{"center": [0.0, 0.0], "radius": 0.05}],
            "robots": {"count": 1, "battery": [80]}, "dock": {"center": [0.8, 0.0]}}


@pytest.fixture(scope="module")
def cut_ring():
    """A repelling goal fire whose ring of minima a tree cuts: an arc of zeros of grad U,
    which yields undecided boxes (tests/quality/test_equilibria_traps.py)."""
    doc = tomllib.loads(dumps_scenario(load_scenario("paper-code")))
    doc["name"] = "cut-ring"
    doc["trees"] = [{"center": [0.42, -0.5], "radius": 0.05}]
    doc["potential"]["rho0"] = 0.3
    return parse(doc)


def _widest(boxes):
    return max(max(b[0][1] - b[0][0], b[1][1] - b[1][0]) for b in boxes)


def test_max_boxes_of_the_settings_stops_the_paving_and_is_named():
    rep = find_critical_points(load_scenario("paper"), (0.0, -0.5),
                               settings=QUICK.replace(max_boxes=10), revalidate=False)
    assert not rep.complete and rep.undecided
    assert rep.exhausted_budgets == ("box budget max_boxes=10 exhausted",)
    assert rep.stats["max_boxes"] == 10 and rep.stats["boxes"] == 11


def test_an_explicit_max_boxes_overrides_the_settings():
    rep = find_critical_points(load_scenario("paper"), (0.0, -0.5), max_boxes=10,
                               settings=QUICK.replace(max_boxes=10**6), revalidate=False)
    assert rep.exhausted_budgets == ("box budget max_boxes=10 exhausted",)


def test_the_paving_ran_to_its_end_names_no_budget():
    rep = find_critical_points(load_scenario("paper"), (0.0, -0.5), settings=QUICK,
                               revalidate=False)
    assert rep.complete and rep.exhausted_budgets == ()
    assert rep.stats["max_boxes"] == QUICK.max_boxes == 200_000


def test_max_undecided_boxes_of_the_settings_stops_the_paving(cut_ring):
    rep = find_critical_points(cut_ring, (0.0, -0.5), revalidate=False,
                               settings=QUICK.replace(max_undecided_boxes=5))
    (note,) = rep.exhausted_budgets
    assert note.startswith("undecided-box budget max_undecided_boxes=5 exhausted")
    # The quick budget lets the arc's boxes (166 of them) all be collected.
    full = find_critical_points(cut_ring, (0.0, -0.5), revalidate=False, settings=QUICK)
    assert full.exhausted_budgets == () and 5 < len(full.undecided) <= 500


def test_arc_width_of_the_settings_decides_where_arc_boxes_are_given_up(cut_ring):
    own = find_critical_points(cut_ring, (0.0, -0.5), revalidate=False, settings=QUICK)
    wide = find_critical_points(cut_ring, (0.0, -0.5), revalidate=False,
                                settings=QUICK.replace(arc_width=0.05))
    assert own.stats["arc_boxes"] > 0 and wide.stats["arc_boxes"] > 0
    assert _widest(own.undecided) < QUICK.arc_width <= _widest(wide.undecided) < 0.05
    assert not own.complete and not wide.complete


def test_saddle_check_horizon_reaches_the_continued_flow(monkeypatch):
    # Starts on the axis behind the tree stop at its saddle and are continued.
    horizons = []
    real = basins_module._continue_flow

    def spy(f, q, g, cps, tol, horizon):
        horizons.append(horizon)
        return real(f, q, g, cps, tol, horizon)

    monkeypatch.setattr(basins_module, "_continue_flow", spy)
    s = parse(ONE_TREE)
    basins(s, (0.8, 0.0), n=9, saddle_check_horizon=40.0)
    assert horizons == [40.0]
    basins(s, (0.8, 0.0), n=9)
    assert horizons == [40.0, QUICK.saddle_check_horizon]


@pytest.mark.parametrize("bad", [0.0, -1.0, float("inf"), float("nan"), True, "400"])
def test_a_bad_saddle_check_horizon_is_refused_by_name(bad):
    with pytest.raises(InvalidArgument, match=r"saddle_check_horizon=") as e:
        basins(parse(ONE_TREE), (0.8, 0.0), n=3, saddle_check_horizon=bad)
    assert "saddle_check_horizon must be a positive finite number" in str(e.value)


def test_the_convergence_claims_pass_their_settings_to_the_basins(monkeypatch):
    from proofs import claim_s2_1_convergence as conv

    seen = []
    real = conv.basins

    def spy(*args, **kwargs):
        seen.append({k: kwargs.get(k) for k in ("max_steps", "saddle_check_horizon",
                                                 "discrete")})
        return real(*args, **kwargs)

    monkeypatch.setattr(conv, "basins", spy)
    settings = QUICK.replace(basin_flow_steps=40, saddle_check_horizon=60.0)
    conv._analysis(parse(ONE_TREE), settings)
    flow = [k for k in seen if not k["discrete"]]
    assert flow and all(k["max_steps"] == 40 and k["saddle_check_horizon"] == 60.0
                        for k in flow)


def test_an_enumeration_stopped_by_max_boxes_names_it_in_the_inconclusive_reason():
    (spec,) = [c for c in collect_claims() if c.spec.id == "eq24.equilibrium-solutions"]
    settings = QUICK.replace(max_boxes=10, sensitivity_runs=0)
    s = parse(ONE_TREE)
    (outcome,) = run_claims([spec], {s.name: s}, settings).claims
    (result,) = outcome.results
    assert result.status is Status.INCONCLUSIVE
    assert "box budget max_boxes=10 exhausted" in result.evidence["reason"]
    # With the profile's own budget the same claim concludes.
    (outcome,) = run_claims([spec], {s.name: s}, QUICK.replace(sensitivity_runs=0)).claims
    assert outcome.results[0].status is Status.PROVED
    assert np.isfinite(outcome.results[0].evidence["goals"][0]["certification_stats"]["boxes"])
