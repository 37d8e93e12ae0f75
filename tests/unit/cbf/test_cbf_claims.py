"""The §2.6 claims run end to end on both presets (reduced search budgets)."""

import math
from pathlib import Path

import pytest

from apfcheck.claims import collect_claims, run_claims
from apfcheck.scenario import load_scenario
from apfcheck.settings import get_profile

CLAIMS = Path(__file__).resolve().parents[3] / "proofs" / "claim_s2_6_cbf.py"


@pytest.fixture(scope="module")
def audit():
    claims = collect_claims([CLAIMS], include_builtin=False)
    scenarios = {name: load_scenario(name) for name in ("paper", "paper-code")}
    settings = get_profile("quick").replace(search_samples=100, hypothesis_max_examples=10)
    return run_claims(claims, scenarios, settings)


def _result(audit, claim_id, scenario):
    (outcome,) = [c for c in audit.claims if c.spec.id == claim_id]
    (result,) = [r for r in outcome.results if r.scenario == scenario]
    return result


def test_all_three_claims_are_collected(audit):
    assert sorted(c.spec.id for c in audit.claims) == [
        "cbf.feasibility", "cbf.forward-invariance", "cbf.liveness"]


@pytest.mark.parametrize("scenario", ["paper", "paper-code"])
def test_feasibility_is_proved_and_the_sampled_solves_agree(audit, scenario):
    r = _result(audit, "cbf.feasibility", scenario)
    assert r.status == "PROVED"
    assert all(k.endswith(":optimal") for k in r.evidence["statuses"])
    assert r.evidence["outside_safe_set_example"]["status"] == "fallback"


def test_liveness_is_refuted_by_a_rechecked_deadlock_where_robots_do_not_repel(audit):
    # paper-code's own nominal has no robot-robot term: its dock-fire swap is a rest point.
    r = _result(audit, "cbf.liveness", "paper-code")
    assert r.status == "REFUTED"
    assert r.revalidation is not None and r.revalidation.ok
    assert "reference force of apfcheck.replay" in r.revalidation.method
    assert r.witness.kind == "state"
    assert r.corrected.status == "PROVED"


def test_liveness_has_no_rest_point_where_robots_repel(audit):
    # paper's own nominal pushes a pair at h = 0 apart, so the filter passes it: no rest point.
    r = _result(audit, "cbf.liveness", "paper")
    assert r.status == "NOT_REFUTED"
    swap = r.evidence["scenario_swap"]
    assert swap["kkt_rest"] is False and swap["lambda_float"] < 0
    assert min(math.hypot(*u) for u in swap["u_filtered"]) > 0.09
    assert r.corrected.status == "PROVED"


def test_forward_invariance_paper_proved_with_sampled_condition(audit):
    r = _result(audit, "cbf.forward-invariance", "paper")
    assert r.status == "PROVED"
    assert r.corrected.status == "PROVED"
    head_on = r.evidence["linear_head_on_min_h_by_alpha_dt"]
    assert head_on["0.5"] >= -1e-12 and head_on["1.0"] >= -1e-12 and head_on["1.5"] < 0
    assert r.evidence["state_violating_at_a_1.5"]["h_next_float"] < 0
    # apfcheck.sim's filter="cbf" runs alpha * dt = 1: on the edge of the condition, still safe.
    assert r.evidence["preset_episode_min_h"] >= -1e-9


def test_forward_invariance_paper_code_is_searched_with_a_budget(audit):
    r = _result(audit, "cbf.forward-invariance", "paper-code")
    assert r.status in ("NOT_REFUTED", "REFUTED")
    if r.status == "NOT_REFUTED":
        assert r.evidence["search_budget"]["episodes"] >= 20
    else:
        assert r.revalidation.ok
    assert r.evidence["preset_episode_min_h_control_points"] > 0


def test_the_liveness_perturbation_test_runs_settings_liveness_jitters():
    (liveness,) = [c for c in collect_claims([CLAIMS], include_builtin=False)
                   if c.spec.id == "cbf.liveness"]
    settings = get_profile("quick").replace(search_samples=100, hypothesis_max_examples=10,
                                            sensitivity_runs=0, liveness_jitters=3)
    run = run_claims([liveness], {"paper-code": load_scenario("paper-code")}, settings)
    (r,) = run.claims[0].results
    assert r.status == "REFUTED"
    perturbation = r.evidence["perturbation"]
    assert perturbation["jitters"] == 3 and len(perturbation["steps_run"]) == 3
    assert " of 3 jitters of size " in r.message
