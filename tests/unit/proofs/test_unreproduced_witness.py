"""A violation the independent replay does not reproduce is no witness: the trajectory claims
try the next-worst episodes, and with none reproduced the verdict is INCONCLUSIVE, not an
ERROR from a failed re-validation (seen on ``paper`` under robot-radius = 0.04)."""

from types import SimpleNamespace

import pytest

from apfcheck.claims import Status
from apfcheck.replay import Replayed
from proofs import claim_s3_simulation as sim


def _bad(margins):
    return [(f"toml{k}", SimpleNamespace(margin=m, holds=False)) for k, m in enumerate(margins)]


def test_the_first_reproduced_violation_is_kept_not_the_worst(monkeypatch):
    monkeypatch.setattr(sim, "_fixed_toml", lambda toml: toml)
    tried = []

    def witness_of(toml, m):
        tried.append(toml)
        return f"w:{toml}", Replayed(toml == "toml1", m.margin, 7, "")

    toml, _, w, rep = sim._first_reproduced(_bad([-0.3, -0.2, -0.1]), witness_of, tries=3)
    assert (toml, w, rep.ok) == ("toml1", "w:toml1", True)
    assert tried == ["toml0", "toml1"]


@pytest.mark.parametrize("tries", [3, 2])
def test_violations_are_tried_within_the_work_budget_only(monkeypatch, tries):
    monkeypatch.setattr(sim, "_fixed_toml", lambda toml: toml)
    tried = []

    def witness_of(toml, m):
        tried.append(toml)
        return None, Replayed(False, 0.01, 7, "")

    bad = _bad([-0.5, -0.4, -0.3, -0.2, -0.1])
    assert sim._first_reproduced(bad, witness_of, tries=tries) is None
    assert len(tried) == tries
    v = sim._unreproduced(bad, [None] * 11, {"episodes": 11}, "a tree entry", tries=tries,
                          window=50)
    assert v.status is Status.INCONCLUSIVE
    assert "5 of 11 episodes" in v.message and "not reproducible" in v.evidence["reason"]
    assert v.evidence["finder_margins"] == [-0.5, -0.4, -0.3][:tries]
    # The reason names the budgets that ran out, with their values.
    assert (f"witness_tries={tries} exhausted: {tries} tried, each within replay_window=50 "
            "steps") in v.evidence["reason"]


def test_violations_are_sorted_worst_first_and_holding_runs_dropped():
    def monitor(r):
        return SimpleNamespace(margin=r, holds=r >= 0)

    runs = [("a", 0.2), ("b", -0.1), ("c", -0.4)]
    assert [t for t, _ in sim._violations(sim._measured(runs, monitor))] == ["c", "b"]
