"""Shipped claims on scenarios the presets never exercise: each gets a real verdict or a
not-applicable record naming the missing need, never an ERROR."""

import dataclasses

import pytest

from apfcheck.claims import Status, collect_claims, run_claims
from apfcheck.scenario import load_scenario
from apfcheck.settings import get_profile

SETTINGS = get_profile("quick")


@pytest.fixture(scope="module")
def shipped():
    return {c.spec.id: c for c in collect_claims()}


def audit(shipped, scenario, *ids):
    return run_claims([shipped[i] for i in ids], {scenario.name: scenario}, SETTINGS)


def only_result(outcome):
    (result,) = outcome.results
    assert result.status is not Status.ERROR, result.message
    return result


def variant(name, **parts):
    base = load_scenario("paper")
    return dataclasses.replace(base, name=name, **{
        key: dataclasses.replace(getattr(base, key), **value) for key, value in parts.items()})


def test_zero_fires_makes_the_fire_claims_not_applicable(shipped):
    """Defect 6: they were ERROR (shapes (5,1,2) against (1,0))."""
    s = dataclasses.replace(load_scenario("paper"), name="no-fires", fires=())
    run = audit(shipped, s, "sim.fires-extinguished", "sim.nearest-fire", "energy.never-depleted")
    fires_out, nearest, depleted = run.claims
    for outcome in (fires_out, nearest):
        assert outcome.results == ()
        (na,) = outcome.not_applicable
        assert (na.scenario, na.reason) == ("no-fires", "needs fires: the scenario has none")
    # A claim that does not need fires still runs on the same scenario.
    assert only_result(depleted).status in (Status.REFUTED, Status.NOT_REFUTED)


def test_k_rep_zero_gives_thm3_hypotheses_a_verdict(shipped):
    """Defect 7: IndexError on the repulsive terms, which are all 0."""
    s = variant("no-repulsion", potential={"k_rep": 0.0})
    result = only_result(audit(shipped, s, "thm3.hypotheses").claims[0])
    assert result.status is Status.PROVED
    # U = U_att: the certified Lipschitz constant is k_att itself.
    assert result.evidence["lipschitz_float"] == pytest.approx(s.potential.k_att)


def test_two_trees_on_one_spot_give_a_witness_that_revalidates(shipped):
    """Defect 8: the witness said k_rep/rho0^4 = 187.5 where the re-check measured 375.
    (The C^2 jump is the finding model.hessian-jump; its mpmath check must agree.)"""
    base = load_scenario("paper")
    twin = dataclasses.replace(base, name="twin", trees=(base.trees[0], base.trees[0]))
    result = only_result(audit(shipped, twin, "model.hessian-jump").claims[0])
    assert result.status is Status.PROVED, result.message
    assert result.evidence["coincident_switching_terms"] == 2
    jump = 2 * twin.potential.k_rep / twin.potential.rho0 ** 4
    assert result.evidence["mpmath_second_derivative_inside"] == pytest.approx(jump)
    # One tree per spot keeps the paper's single-term jump.
    single = only_result(audit(shipped, base, "model.hessian-jump").claims[0])
    assert single.evidence["coincident_switching_terms"] == 1


def test_one_robot_makes_the_pair_claims_not_applicable(shipped):
    """Defect 9: cbf.liveness ERROR (Hypothesis max_value=1 < min_value=2)."""
    s = variant("solo", robots={"count": 1, "battery": (90.0,)})
    run = audit(shipped, s, "cbf.liveness", "thm2.collision-avoidance", "cbf.feasibility")
    liveness, thm2, feasibility = run.claims
    for outcome in (liveness, thm2):
        assert outcome.results == ()
        assert outcome.not_applicable_for("solo").reason == (
            "needs robots>=2: the scenario has 1 robot")
    assert only_result(feasibility).status is Status.PROVED


def test_a_file_named_like_a_preset_is_not_the_preset(shipped, tmp_path):
    """Defect 11: a user file named paper ran the preset-only claims as the preset."""
    path = tmp_path / "mine.toml"
    path.write_text('name = "paper-code"\n')
    mine = load_scenario(str(path))
    run = audit(shipped, mine, "paper-vs-code")
    (na,) = run.claims[0].not_applicable
    assert "not the shipped preset 'paper-code'" in na.reason
    assert run.scenario_info["paper-code"]["preset"] is None
    assert run.scenario_info["paper-code"]["file"] == str(path)


def test_paper_vs_code_compares_with_the_shipped_text_not_a_file_named_paper(shipped, tmp_path):
    path = tmp_path / "paper.toml"
    path.write_text('name = "paper"\n')  # defaults everywhere: nothing like the paper
    scenarios = {"paper-code": load_scenario("paper-code"), "paper": load_scenario(str(path))}
    run = run_claims([shipped["paper-vs-code"]], scenarios, SETTINGS)
    outcome = run.claims[0]
    result = outcome.result_for("paper-code")
    assert result.status is Status.REFUTED and result.revalidation.ok
    shipped_text = load_scenario("paper")
    rows = {r["aspect"]: r for r in result.witness.data["rows"]}
    assert rows["number of trees"]["paper"] == len(shipped_text.trees) == 2
    assert outcome.not_applicable_for("paper").missing == ("preset:paper-code",)


def test_unicycles_without_the_robotarium_filter_are_not_judged_by_its_model(shipped):
    code = load_scenario("paper-code")
    s = dataclasses.replace(code, name="bare-unicycles",
                            sim=dataclasses.replace(code.sim, filter="none"))
    result = only_result(audit(shipped, s, "cbf.forward-invariance").claims[0])
    assert result.status is Status.INCONCLUSIVE
    assert result.evidence["reason"] == "no sampled-data model for unicycles with filter 'none'"


def test_a_robot_that_reaches_no_fire_refutes_nearest_fire_with_a_checked_witness(shipped):
    # Five steps are too few to reach any fire: every robot is a robot that reaches none, and
    # the witness stands at the run's last step (it was an ERROR on a step of -1).
    s = variant("short", sim={"steps": 5})
    (outcome,) = audit(shipped, s, "sim.nearest-fire").claims
    result = only_result(outcome)
    assert result.status is Status.REFUTED
    assert "reach no fire in 5 steps" in result.message
    assert result.witness.data["step"] == 5
    assert result.revalidation.ok, result.revalidation.detail
