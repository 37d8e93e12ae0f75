"""A sweep on an in-process LocalCluster: rows, invalid points, cache and resume."""

import pytest

from apfcheck.scenario import parse
from apfcheck.scenario.io import _to_document
from apfcheck.settings import get_profile
from apfcheck.sweep.params import Sample, parse_param, sample_points
from apfcheck.sweep.run import read_table, run_sweep

distributed = pytest.importorskip("distributed")

# One robot, one tree, the dock far: equilibria are cheap here.
DOC = _to_document(parse({"name": "one-tree",
                          "trees": [{"center": [0.0, 0.0], "radius": 0.05}],
                          "robots": {"count": 1, "battery": [80]},
                          "dock": {"center": [0.8, 0.0]}}))
ITEMS = ("measure:equilibria",)


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                       dashboard_address=":0")
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def _sweep(client, out, spec, *, resume):
    ranges = [parse_param(spec, DOC)]
    pts = sample_points(ranges, Sample("grid"))
    return run_sweep(DOC, ranges, pts, ITEMS, out, client=client,
                     settings=get_profile("quick"), resume=resume, sample=Sample("grid"))


def test_sweep_rows_invalid_point_and_resume(client, tmp_path):
    # k_rep = -0.1 is rejected by the loader: recorded with its reason, the sweep goes on.
    res = _sweep(client, tmp_path, "potential.k_rep=-0.1:0.3:3", resume=False)
    rows = read_table(res.table)
    assert [r["point"] for r in rows] == [0, 1, 2]
    assert res.invalid == 1 and res.computed == 2
    bad = rows[0]
    assert bad["valid"] is False and "potential.k_rep" in bad["reason"]
    good = rows[1:]
    assert all(r["valid"] and r["equilibria.no_false_minimum"] == "PROVED" for r in good)
    assert all(r["apfcheck_version"] and r["scenario_sha256"] for r in good)

    # Resume over a finer grid sharing two points (0.1 and 0.3 are in both): only the
    # missing one runs, the shared ones come from the cache.
    res2 = _sweep(client, tmp_path, "potential.k_rep=0.1:0.3:3", resume=True)
    assert res2.cached == 2 and res2.computed == 1
    rows2 = read_table(res2.table)
    assert len(rows2) == 3 and rows2[1]["equilibria.no_false_minimum"] == "PROVED"

    # Without --resume everything is recomputed.
    res3 = _sweep(client, tmp_path, "potential.k_rep=0.1:0.3:3", resume=False)
    assert res3.cached == 0 and res3.computed == 3


def test_claim_rows_carry_the_corrected_status_and_numeric_evidence():
    from apfcheck.sweep.run import table_row

    rec = {"status": "PROVED", "robustness": "robust", "message": "m", "duration_s": 0.5,
           "corrected_status": "PROVED", "evidence.preset_episode_min_h": -0.25}
    row = table_row(0, {"cbf.alpha": 2.0}, ("claim:cbf.forward-invariance",),
               {"claim:cbf.forward-invariance": rec}, "h", None)
    assert row["cbf.forward-invariance.status"] == "PROVED"
    assert row["cbf.forward-invariance.corrected_status"] == "PROVED"
    assert row["cbf.forward-invariance.evidence.preset_episode_min_h"] == -0.25
    assert "cbf.forward-invariance.duration_s" not in row and row["duration_s"] == 0.5


def test_equilibria_measure_has_a_verdict_per_goal():
    # Theorem 1 is per goal: the per-goal columns must say which goals the aggregate's
    # false minima belong to, and the aggregate is REFUTED iff some goal is.
    from apfcheck.equilibria import scenario_goals
    from apfcheck.scenario import dumps_scenario, load_scenario
    from apfcheck.settings import get_profile
    from apfcheck.sweep.evaluate import evaluate_point

    s = load_scenario("paper-code")
    rec = evaluate_point(dumps_scenario(s), ("measure:equilibria",),
                         get_profile("quick"))["measure:equilibria"]
    specs = [spec for spec, _ in scenario_goals(s)]
    per = {spec: rec[f"{spec}.no_false_minimum"] for spec in specs}
    refuted = [spec for spec in specs if per[spec] == "REFUTED"]
    assert refuted and rec["goals_with_false_minimum"] == ",".join(refuted)
    assert rec["false_minima"] == sum(rec[f"{spec}.false_minima"] for spec in specs)
    assert rec["no_false_minimum"] == "REFUTED"
