"""The typed evidence payloads give exactly the JSON the committed audit records."""

import json
from pathlib import Path

import pytest

from apfcheck.claims import Verdict, Witness
from apfcheck.claims.evidence import CertifiedPoint, EpisodeBudget, TrajectoryWitness, plain
from apfcheck.claims.verdict import PremiseFails
from apfcheck.errors import InvalidArgument

REPORT = Path(__file__).resolve().parents[3] / "reports" / "paper" / "report.json"


@pytest.fixture(scope="module")
def results():
    claims = json.loads(REPORT.read_text())["claims"]
    return {(c["id"], r["scenario"]): r for c in claims for r in c["results"]}


def _dumped(value):
    """The report's serialisation, so key order and float text are compared too."""
    return json.dumps(value, indent=2, ensure_ascii=False, allow_nan=False)


def test_certified_point_witness_data_is_the_recorded_witness(results):
    recorded = results[("thm1.convergence", "paper")]["witness"]
    assert recorded["kind"] == "critical_point"
    p = CertifiedPoint(recorded["type"], tuple(recorded["point"]), 0.5, certified=True,
                       revalidated=True, enclosure=tuple(map(tuple, recorded["enclosure"])),
                       hessian_eigenvalues=tuple(recorded["hessian_eigenvalues"]),
                       on_switching_circle=recorded["on_switching_circle"],
                       goal=tuple(recorded["goal"]), goal_spec=recorded["goal_spec"])
    witness = Witness("critical_point", p.witness_data())
    assert _dumped(witness.to_json_dict()) == _dumped(recorded)


def test_certified_point_summary_is_the_recorded_entry(results):
    minima = results[("thm3.asymptotic-stability", "paper")]["corrected"]["evidence"]["minima"]
    for entry in minima:
        p = CertifiedPoint(entry["type"], tuple(entry["point"]), entry["U"],
                           certified=entry["certified"], revalidated=entry["revalidated"],
                           goal_spec=entry["goal"])
        assert _dumped(p.to_json_dict()) == _dumped(entry)
    goals = results[("thm1.convergence", "paper")]["evidence"]["goals"]
    entry = goals[0]["critical_points"][1]
    p = CertifiedPoint(entry["type"], tuple(entry["point"]), entry["U"], certified=True,
                       revalidated=True)
    assert list(p.to_json_dict()) == ["type", "point", "certified", "revalidated", "U"]


def test_certified_point_summary_rounds_and_lists_the_ring():
    p = CertifiedPoint("minimum", (0.1234567891234, 1.0), 2.0, certified=True, revalidated=None,
                       ring={"center": (0.0, 0.0), "radius": 0.3,
                             "radius_enclosure": (0.29, 0.31)})
    assert p.to_json_dict() == {"type": "minimum", "point": [0.123456789, 1.0],
                                "certified": True, "revalidated": None, "U": 2.0,
                                "ring_radius": 0.3, "ring_center": [0.0, 0.0]}


@pytest.mark.parametrize(("claim", "scenario"), [
    ("energy.never-depleted", "paper"), ("energy.never-depleted", "paper-code"),
    ("sim.return-to-charge", "paper"), ("sim.return-to-charge", "paper-code"),
])
def test_episode_budget_is_the_recorded_budget(results, claim, scenario):
    recorded = results[(claim, scenario)]["evidence"]["search_budget"]
    b = EpisodeBudget(recorded["episodes"], tuple(recorded["seeds"]),
                      recorded["steps_per_episode"], recorded["startup_steps"],
                      recorded["filter"])
    if "within_steps" in recorded:
        b = b.deadline(recorded["within_steps"])
    verdict = Verdict.not_refuted("no violation", budget=b)
    assert _dumped(dict(verdict.evidence)["search_budget"]) == _dumped(recorded)


@pytest.mark.parametrize("claim", ["sim.no-tree-collisions", "energy.never-depleted",
                                   "sim.nearest-fire"])
def test_trajectory_witness_is_the_recorded_witness(results, claim):
    recorded = results[(claim, "paper")]["witness"]
    assert recorded["kind"] == "trajectory"
    fixed = {"kind", "scenario_toml", "step", "robots", "finder_positions", "finder_step",
             "finder_value", "replay_value", "replay_step", "replay_tolerance", "chaotic"}
    w = TrajectoryWitness(recorded["scenario_toml"], recorded["step"],
                          tuple(recorded["robots"]),
                          extra={k: v for k, v in recorded.items() if k not in fixed},
                          finder_positions=recorded.get("finder_positions"))
    if "finder_step" in recorded:
        assert recorded["finder_step"] == recorded["step"]
        w = w.found(recorded["finder_value"]).replayed(
            value=recorded["replay_value"], step=recorded["replay_step"],
            tolerance=recorded["replay_tolerance"], chaotic=recorded["chaotic"])
    assert _dumped(Witness("trajectory", w).to_json_dict()) == _dumped(recorded)


def test_payloads_nested_in_evidence_become_plain_mappings():
    b = EpisodeBudget(1, (42,), 10, 0, "cbf")
    v = Verdict.inconclusive("replay did not reproduce", reason="chaotic",
                             evidence={"search_budget": b, "tried": [b]})
    assert v.evidence["search_budget"] == b.to_json_dict()
    assert v.evidence["tried"] == [b.to_json_dict()]
    p = PremiseFails("robots repel", "no", evidence={"own": {"search_budget": b}})
    assert p.evidence["own"]["search_budget"]["seeds"] == [42]
    untouched = {"a": (1, 2)}
    assert plain(untouched) is untouched


@pytest.mark.parametrize("build", [
    lambda: CertifiedPoint("", (0.0, 0.0), 0.0, certified=True, revalidated=True),
    lambda: CertifiedPoint("saddle", (float("nan"), 0.0), 0.0, certified=True, revalidated=True),
    lambda: CertifiedPoint("saddle", (0.0, 0.0), 0.0, certified=1, revalidated=True),
    lambda: CertifiedPoint("saddle", (0.0, 0.0), 0.0, certified=True, revalidated=True,
                           enclosure=((1.0, 0.0), (0.0, 1.0))),
    lambda: CertifiedPoint("minimum", (0.0, 0.0), 0.0, certified=True, revalidated=True,
                           ring={"radius": 1.0}),
    lambda: CertifiedPoint("saddle", (0.0, 0.0), 0.0, certified=True,
                           revalidated=True).witness_data(),
    lambda: TrajectoryWitness("", 3, (-1,)),
    lambda: TrajectoryWitness("", True, (0,)),
    lambda: TrajectoryWitness("", 3, (0,), extra={"step": 4}),
    lambda: EpisodeBudget(1, (), 10, 0, "none"),
    lambda: EpisodeBudget(1, (1.5,), 10, 0, "none"),
    lambda: EpisodeBudget(1, (1,), -10, 0, "none"),
    lambda: EpisodeBudget(1, (1,), 10, 0, "none", within_steps=-1),
])
def test_validation_rejects_bad_input(build):
    with pytest.raises(InvalidArgument):
        build()
