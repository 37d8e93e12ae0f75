"""The runner: crashes are ERROR, timeouts INCONCLUSIVE, REFUTED only with a re-checked witness."""

import threading
import time
from pathlib import Path

import pytest

from apfcheck.claims import (
    ClaimSpec,
    CollectedClaim,
    Corrected,
    PremiseFails,
    RecheckResult,
    Status,
    Verdict,
    Witness,
    register_rechecker,
    run_claims,
)
from apfcheck.claims import witness as witness_module
from apfcheck.claims.runner import SAFETY_STOP
from apfcheck.errors import InvalidArgument, SolverFailure
from apfcheck.scenario import load_scenario, loads_scenario
from apfcheck.settings import get_profile

SETTINGS = get_profile("quick")


@pytest.fixture(scope="module")
def scenarios():
    return {name: load_scenario(name) for name in ("paper", "paper-code")}


def collected(func, *, id="t.claim", needs=(), timeout_s=None, builtin=True):
    spec = ClaimSpec(id, "§test", "a statement", needs=needs, timeout_s=timeout_s)
    return CollectedClaim(spec=spec, func=func, path=Path("/x/claim_t.py"), builtin=builtin)


def run_one(func, scenarios, **kwargs):
    audit = run_claims([collected(func, **kwargs)], {"paper": scenarios["paper"]}, SETTINGS)
    (outcome,) = audit.claims
    (result,) = outcome.results
    return result


def confirmed(w):
    return RecheckResult(True, "exact rational re-evaluation in SymPy", "difference = 1/3")


def rejected(w):
    return RecheckResult(False, "exact rational re-evaluation in SymPy", "difference = 0")


def expression(recheck=None):
    return Witness("expression", {"lhs": "1/3", "rhs": "0", "difference": "1/3"}, recheck=recheck)


def test_claim_that_raises_is_error_not_refuted(scenarios):
    def crashes(ctx):
        raise ZeroDivisionError("division by zero in eq. 7")

    result = run_one(crashes, scenarios)
    assert result.status is Status.ERROR
    assert result.message == "ZeroDivisionError: division by zero in eq. 7"
    assert result.evidence["exception"] == "ZeroDivisionError"
    assert any("crashes" in frame for frame in result.evidence["traceback"])


SAFETY_LINE = "stopped by the safety time limit of {} s (machine too slow or overloaded)"


def test_claim_past_its_safety_time_limit_is_no_verdict(scenarios):
    finished = []

    def sleeps(ctx):
        time.sleep(30)
        finished.append(ctx)
        return Verdict.proved("never reached")

    result = run_one(sleeps, scenarios, timeout_s=0.2)
    # The limit interrupted the claim rather than waiting for it (no bound on the wall clock).
    assert finished == []
    assert result.status is Status.INCONCLUSIVE
    assert result.message == SAFETY_LINE.format("0.2")
    assert result.evidence["reason"] == SAFETY_LINE.format("0.2")
    # Recorded apart from a budget-exhausted INCONCLUSIVE, which carries no such mark.
    assert result.evidence["stopped_by"] == "safety-time-limit"
    assert 0.15 < result.duration_s < 30


def test_profile_time_limit_applies_when_claim_has_none(scenarios):
    def sleeps(ctx):
        time.sleep(5)

    settings = SETTINGS.replace(claim_timeout_s=0.1)
    audit = run_claims([collected(sleeps)], {"paper": scenarios["paper"]}, settings)
    assert audit.claims[0].results[0].message == SAFETY_LINE.format("0.1")


def test_a_safety_stop_exits_3_whatever_fail_on_says(scenarios):
    def sleeps(ctx):
        time.sleep(5)

    def budget_out(ctx):
        return Verdict.inconclusive("ran out", reason="the box budget of 10 was used up")

    settings = SETTINGS.replace(claim_timeout_s=0.1)
    stopped = run_claims([collected(sleeps)], {"paper": scenarios["paper"]}, settings)
    assert stopped.safety_stops() == ["t.claim @ paper"]
    assert [stopped.exit_code(f) for f in ("never", "refuted", "inconclusive")] == [3, 3, 3]
    # An INCONCLUSIVE that a work budget decided is a verdict of the profile: no exit 3.
    exhausted = run_claims([collected(budget_out)], {"paper": scenarios["paper"]}, settings)
    assert exhausted.safety_stops() == []
    assert exhausted.exit_code("never") == 0 and exhausted.exit_code("inconclusive") == 6


def test_every_profile_time_limit_is_a_safety_net_not_a_budget():
    from apfcheck.settings import PROFILES

    # At least ten times the slowest claim run of the profile on a slow machine (about 60 s
    # for quick under load 6, where the limit of 60 s used to decide verdicts).
    for s in PROFILES.values():
        assert s.claim_timeout_s >= 600
        assert s.sensitivity_run_limit_s >= 600
        assert s.sensitivity_max_s >= 10 * 900


def test_timer_is_disarmed_after_each_claim(scenarios):
    def quick(ctx):
        return Verdict.proved("fast")

    result = run_one(quick, scenarios, timeout_s=0.05)
    time.sleep(0.1)  # a timer left armed would raise here, in the test
    assert result.status is Status.PROVED


def test_solver_failure_is_inconclusive_with_its_reason(scenarios):
    def solver_gives_up(ctx):
        raise SolverFailure("ipopt", "Maximum_Iterations_Exceeded")

    result = run_one(solver_gives_up, scenarios)
    assert result.status is Status.INCONCLUSIVE
    assert result.evidence["reason"] == "Maximum_Iterations_Exceeded"
    assert "ipopt" in result.message


def test_returning_something_else_is_error(scenarios):
    result = run_one(lambda ctx: True, scenarios)
    assert result.status is Status.ERROR
    assert result.message == "claim returned bool, expected a Verdict or PremiseFails"


def test_refuted_with_confirmed_witness_records_revalidation(scenarios):
    result = run_one(lambda ctx: Verdict.refuted("eq. 7 is wrong", expression(confirmed)),
                     scenarios)
    assert result.status is Status.REFUTED
    assert result.message == "eq. 7 is wrong"
    assert result.revalidation == confirmed(None)
    assert result.to_json_dict()["revalidation"] == {
        "ok": True,
        "method": "exact rational re-evaluation in SymPy",
        "detail": "difference = 1/3",
    }


def test_refuted_whose_recheck_fails_is_error(scenarios):
    result = run_one(lambda ctx: Verdict.refuted("eq. 7 is wrong", expression(rejected)),
                     scenarios)
    assert result.status is Status.ERROR
    assert result.message == "witness failed re-validation: difference = 0"
    assert result.revalidation.ok is False
    assert result.witness is not None  # kept, so the report shows what was rejected


def test_refuted_whose_recheck_raises_is_error(scenarios):
    def explodes(w):
        raise ValueError("bad enclosure")

    result = run_one(lambda ctx: Verdict.refuted("x", expression(explodes)), scenarios)
    assert result.status is Status.ERROR
    assert result.message == "witness failed re-validation: ValueError: bad enclosure"
    assert result.revalidation.method == "re-check raised"


def test_refuted_without_any_recheck_is_error(scenarios):
    result = run_one(lambda ctx: Verdict.refuted("x", expression()), scenarios)
    assert result.status is Status.ERROR
    assert result.message == "REFUTED witness has no independent re-check"


def test_registered_rechecker_is_used_when_witness_has_none(scenarios, monkeypatch):
    monkeypatch.setattr(witness_module, "_RECHECKERS", {})
    register_rechecker("expression", confirmed)
    result = run_one(lambda ctx: Verdict.refuted("x", expression()), scenarios)
    assert result.status is Status.REFUTED
    assert result.revalidation.ok


def test_rechecker_for_unknown_kind_is_refused():
    with pytest.raises(InvalidArgument, match="kind must be one of"):
        register_rechecker("hunch", confirmed)


def test_corrected_statement_witness_is_rechecked_too(scenarios):
    def claim_with_correction(ctx):
        return Verdict.refuted(
            "converges to the goal is false",
            expression(confirmed),
            corrected=Corrected(
                "converges to the critical set",
                Verdict.refuted("even that fails", expression(rejected)),
            ),
        )

    result = run_one(claim_with_correction, scenarios)
    assert result.status is Status.REFUTED
    assert result.corrected.statement == "converges to the critical set"
    assert result.corrected.status is Status.ERROR
    assert result.corrected.message.startswith("witness failed re-validation")
    assert result.corrected.revalidation.ok is False


def test_claims_run_only_on_scenarios_they_apply_to(scenarios):
    seen = []

    def records(ctx):
        seen.append((ctx.scenario.name, sorted(ctx.scenarios)))
        return Verdict.proved("ok")

    claims = [
        collected(records, id="only.code", needs=("preset:paper-code",)),
        collected(records, id="anywhere"),
        collected(records, id="unicycles", needs=("dynamics:unicycle", "filter:robotarium")),
        collected(records, id="needs.many", needs=("robots>=6",)),
    ]
    audit = run_claims(claims, scenarios, SETTINGS)
    assert [[r.scenario for r in o.results] for o in audit.claims] == [
        ["paper-code"], ["paper", "paper-code"], ["paper-code"], [],
    ]
    assert seen[0] == ("paper-code", ["paper", "paper-code"])
    assert audit.summary()["PROVED"] == 4
    # Every scenario a claim skipped has a record naming the missing need, in words.
    only_code, anywhere, unicycles, many = audit.claims
    assert anywhere.not_applicable == ()
    (na,) = only_code.not_applicable
    assert (na.scenario, na.missing) == ("paper", ("preset:paper-code",))
    assert na.reason == "needs preset:paper-code: the scenario is the shipped preset 'paper'"
    assert unicycles.not_applicable_for("paper").reason == (
        "needs dynamics:unicycle: the scenario's robots.dynamics is 'single_integrator'; "
        "needs filter:robotarium: the scenario's sim.filter is 'none'")
    assert [n.reason for n in many.not_applicable] == [
        "needs robots>=6: the scenario has 5 robots"] * 2
    doc = audit.to_json_dict()["claims"][0]
    assert doc["not_applicable"] == [{"scenario": "paper", "reason": na.reason,
                                      "missing": ["preset:paper-code"]}]


def test_a_failed_premise_is_not_applicable_not_a_verdict(scenarios):
    def repel_premise(ctx):
        if not ctx.scenario.potential.robots_repel:
            return PremiseFails("robots repel each other (eq. 6)",
                                "potential.robots_repel is false", evidence={"checked": 1})
        return Verdict.proved("robots repel")

    audit = run_claims([collected(repel_premise, id="t.premise",
                                  needs=("dynamics:single_integrator",))],
                       {"paper-code": scenarios["paper-code"], "paper": scenarios["paper"]},
                       SETTINGS.replace(sensitivity_runs=0))
    (outcome,) = audit.claims
    assert [r.scenario for r in outcome.results] == ["paper"]
    # Unmet needs and failed premises share one list, in the run's scenario order.
    (na,) = outcome.not_applicable
    assert na.scenario == "paper-code"
    assert na.reason == ("needs dynamics:single_integrator: the scenario's robots.dynamics is "
                         "'unicycle'")
    assert audit.summary()["REFUTED"] == 0 and audit.summary()["PROVED"] == 1

    audit = run_claims([collected(repel_premise, id="t.premise")],
                       {"paper-code": scenarios["paper-code"], "paper": scenarios["paper"]},
                       SETTINGS.replace(sensitivity_runs=0))
    (outcome,) = audit.claims
    assert [r.scenario for r in outcome.results] == ["paper"]
    na = outcome.not_applicable_for("paper-code")
    assert na.reason == ("premise fails: robots repel each other (eq. 6): "
                         "potential.robots_repel is false")
    assert (na.missing, na.premise, dict(na.evidence)) == ((), "robots repel each other (eq. 6)",
                                                           {"checked": 1})
    assert sum(audit.summary().values()) == 1
    doc = audit.to_json_dict()["claims"][0]["not_applicable"]
    assert doc == [{"scenario": "paper-code", "reason": na.reason, "missing": [],
                    "premise": "robots repel each other (eq. 6)", "evidence": {"checked": 1}}]


def test_a_premise_that_fails_under_a_reading_is_not_assessed_there(scenarios):
    def premise_on_radius(ctx):
        if ctx.scenario.robots.radius > 0.06:
            return PremiseFails("small robots", "robots.radius > 0.06")
        return Verdict.proved("small robots")

    audit = run_claims([collected(premise_on_radius, id="t.radius")],
                       {"paper": scenarios["paper"]}, SETTINGS)
    (result,) = audit.claims[0].results
    (reading,) = [o for o in result.robustness.readings
                  if (o.assumption, o.reading) == ("robot-radius", "safety-radius")]
    assert reading.status == "not-assessed"
    assert "does not apply" in reading.note and "premise fails: small robots" in reading.note


def test_progress_reports_each_run_and_the_end(scenarios):
    calls = []
    run_claims(
        [collected(lambda ctx: Verdict.proved("ok"))],
        scenarios,
        SETTINGS,
        progress=lambda done, total, label: calls.append((done, total, label)),
    )
    assert calls == [(0, 2, "t.claim @ paper"), (1, 2, "t.claim @ paper-code"), (2, 2, "done")]


def test_time_limit_is_enforced_outside_the_main_thread_too(scenarios):
    # A Dask worker runs claims in threads, where SIGALRM cannot reach: a watchdog stops them.
    def spin(ctx):
        while True:
            pass

    results = []

    def target():
        results.append(run_one(lambda ctx: Verdict.proved("ok"), scenarios, timeout_s=1))
        results.append(run_one(spin, scenarios, timeout_s=0.5))

    thread = threading.Thread(target=target)
    thread.start()
    thread.join(timeout=60)
    quick, stuck = results
    assert quick.status is Status.PROVED and "time_limit" not in quick.evidence
    assert stuck.status is Status.INCONCLUSIVE
    assert stuck.evidence["stopped_by"] == SAFETY_STOP
    assert stuck.message.startswith("stopped by the safety time limit")


def test_audit_records_run_metadata(scenarios):
    audit = run_claims(
        [collected(lambda ctx: Verdict.proved("ok"), builtin=False)], scenarios,
        SETTINGS.replace(seed=5),
    )
    assert audit.profile == "quick" and audit.seed == 5
    assert audit.scenarios == ("paper", "paper-code")
    assert audit.started_at.endswith("+00:00")
    assert set(audit.versions) >= {"numpy", "sympy", "scipy", "casadi", "cvxpy", "clarabel",
                                   "codac", "hypothesis"}
    assert audit.versions["numpy"] != "absent"
    info = audit.scenario_info["paper"]
    assert info["description"] == scenarios["paper"].description
    assert [(a["id"], a["text"]) for a in info["assumptions"]] == [
        (a.id, a.text) for a in scenarios["paper"].assumptions]
    idle = next(a for a in info["assumptions"] if a["id"] == "idle-rule")
    avoid = scenarios["paper"].assumption("idle-rule").readings[1]
    assert idle["readings"][1] == {"name": "avoid", "set": {"sim.idle": "avoid"},
                                   "cites": avoid.cites}
    assert avoid.cites.startswith("§1.3")
    assert info["census"]["counts"]["uncovered"] == 0
    assert loads_scenario(info["toml"]) == scenarios["paper"]
    assert audit.claims[0].claims_path == "/x/claim_t.py"


def test_run_claims_validates_its_arguments(scenarios):
    with pytest.raises(InvalidArgument, match="differs from the scenario's name"):
        run_claims([], {"other": scenarios["paper"]}, SETTINGS)
    with pytest.raises(InvalidArgument, match="CollectedClaim"):
        run_claims([lambda ctx: None], scenarios, SETTINGS)
    with pytest.raises(InvalidArgument, match="settings"):
        run_claims([], scenarios, "quick")
    twice = collected(lambda ctx: Verdict.proved("ok"))
    with pytest.raises(InvalidArgument, match="appears twice"):
        run_claims([twice, twice], scenarios, SETTINGS)


def test_keyboard_interrupt_is_not_swallowed(scenarios):
    def interrupted(ctx):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_one(interrupted, scenarios)
