"""sim.no-tree-collisions says "touched" when the smallest body gap is exactly 0.

Contact without entry is not a violation of "no robot body enters a tree", but the verdict
must not claim that no body touched one.
"""

from types import SimpleNamespace

# The shipped name of the claim module: a bare `proofs` import would shadow the stand-in
# package that tests/unit/claims/test_collect.py installs under that name.
from apfcheck.proofs import claim_s3_simulation as s3

from apfcheck.sim.monitors import MonitorResult


def _verdict_for_gap(monkeypatch, gap: float):
    monkeypatch.setattr(s3, "_runs", lambda ctx: ([("toml", None)], {"episodes": 1}))
    monkeypatch.setattr(s3, "no_tree_entry",
                        lambda r: MonitorResult("tree_entry", gap, 7, (0,), {"tree": 0}))
    return s3.check_no_tree_collisions(SimpleNamespace(scenario=None))


def test_a_gap_of_zero_is_reported_as_contact(monkeypatch):
    v = _verdict_for_gap(monkeypatch, 0.0)
    assert v.status.value == "NOT_REFUTED"
    assert "no robot body touched a tree" not in v.message
    assert "touched a tree (gap 0)" in v.message


def test_a_positive_gap_says_no_body_touched(monkeypatch):
    v = _verdict_for_gap(monkeypatch, 0.01)
    assert v.message.startswith("no robot body touched a tree")
