"""The sensitivity pass: touches are found by computation, verdicts that flip under a reading
are reading-dependent, and what was not re-run says why."""

import time
from pathlib import Path

import pytest
from suite_helpers import idle_rule_toml

from apfcheck.claims import ClaimSpec, CollectedClaim, Verdict, run_claims
from apfcheck.claims.robustness import ReadingOutcome, judge
from apfcheck.scenario import loads_scenario
from apfcheck.settings import get_profile

SCENARIO = '''name = "toy"

[sim]
dt = 1.0

[[assumptions]]
id = "step"
text = "one step per iteration"
readings = [
    { name = "unit", set = { sim.dt = 1.0 } },
    { name = "half", set = { sim.dt = 0.5 } },
    { name = "tenth", set = { sim.dt = 0.1 } },
]

''' + idle_rule_toml("idle") + '''
[[assumptions]]
id = "fixed"
text = "no readings: nothing to vary"
'''

SETTINGS = get_profile("quick")


def collected(func, *, id, kind="paper"):
    spec = ClaimSpec(id, "§test", "a statement", scenarios="any", kind=kind)
    return CollectedClaim(spec=spec, func=func, path=Path("/x/claim_t.py"), builtin=True)


def reads_dt(ctx):
    # Holds for dt < 0.2 only: a verdict that flips under the "tenth" reading.
    if ctx.scenario.sim.dt < 0.2:
        return Verdict.proved("small step")
    return Verdict.not_refuted("nothing found", budget={"samples": 1})


def reads_dt_same(ctx):
    _ = ctx.scenario.sim.dt
    return Verdict.proved("independent of the step")


def reads_nothing(ctx):
    return Verdict.proved("1 + 1 = 2")


@pytest.fixture(scope="module")
def audit():
    s = loads_scenario(SCENARIO)
    claims = [collected(reads_dt, id="t.flips"), collected(reads_dt_same, id="t.same"),
              collected(reads_nothing, id="t.none", kind="finding")]
    return run_claims(claims, {"toy": s}, SETTINGS)


def robustness(audit, claim_id):
    (outcome,) = [o for o in audit.claims if o.spec.id == claim_id]
    return outcome.results[0].robustness


def test_a_check_that_reads_dt_touches_the_step_assumption_only(audit):
    r = robustness(audit, "t.same")
    assert r.touched == ("step",)
    assert [(o.assumption, o.reading, o.status) for o in r.readings] == [
        ("step", "half", "PROVED"), ("step", "tenth", "PROVED")]
    assert r.status == "robust"


def test_a_check_that_reads_nothing_touches_nothing(audit):
    r = robustness(audit, "t.none")
    assert r.touched == () and r.readings == ()
    assert r.status == "robust"


def test_a_verdict_that_flips_under_a_reading_is_reading_dependent(audit):
    r = robustness(audit, "t.flips")
    assert r.status == "reading-dependent"
    assert [(o.reading, o.status) for o in r.changed] == [("tenth", "PROVED")]
    assert "step=tenth gives PROVED" in r.reason


def test_report_json_has_kind_and_robustness_everywhere(audit):
    doc = audit.to_json_dict()
    assert [c["kind"] for c in doc["claims"]] == ["paper", "paper", "finding"]
    for c in doc["claims"]:
        for r in c["results"]:
            assert r["robustness"]["status"] in ("robust", "reading-dependent", "not-assessed")
            assert isinstance(r["robustness"]["readings"], list)
    assert doc["sensitivity"]["reruns_made"] == 4
    assert doc["sensitivity"]["runs_budget"] == SETTINGS.sensitivity_runs


def test_budget_leaves_reruns_not_assessed_with_the_reason():
    s = loads_scenario(SCENARIO)
    audit = run_claims([collected(reads_dt_same, id="t.same")], {"toy": s},
                       SETTINGS.replace(sensitivity_runs=1))
    r = audit.claims[0].results[0].robustness
    assert [o.status for o in r.readings] == ["PROVED", "not-assessed"]
    assert r.status == "not-assessed"
    assert "budget of 1 re-runs" in r.reason
    assert audit.sensitivity["reruns_left_out"] == 1


def test_pass_off_marks_every_result_not_assessed():
    s = loads_scenario(SCENARIO)
    audit = run_claims([collected(reads_dt, id="t.flips")], {"toy": s},
                       SETTINGS.replace(sensitivity_runs=0))
    r = audit.claims[0].results[0].robustness
    assert r.status == "not-assessed" and "off" in r.reason


def test_a_rerun_that_crashes_is_not_assessed_not_a_change():
    def crashes_on_half(ctx):
        if ctx.scenario.sim.dt == 0.5:
            raise RuntimeError("boom")
        return Verdict.proved("fine")

    s = loads_scenario(SCENARIO)
    audit = run_claims([collected(crashes_on_half, id="t.crash")], {"toy": s}, SETTINGS)
    r = audit.claims[0].results[0].robustness
    assert r.status == "not-assessed"
    assert r.readings[0].status == "not-assessed" and "ERROR" in r.readings[0].note


def test_paper_refutations_count_robust_ones_apart():
    from apfcheck.claims import RecheckResult, Witness

    def refutes(ctx):
        _ = ctx.scenario.sim.dt
        w = Witness("expression", {"lhs": "1", "rhs": "0", "difference": "1"},
                    recheck=lambda w: RecheckResult(True, "exact", "1 != 0"))
        return Verdict.refuted("1 != 0", w)

    s = loads_scenario(SCENARIO)
    audit = run_claims([collected(refutes, id="t.ref"), collected(refutes, id="t.find",
                                                                  kind="finding")],
                       {"toy": s}, SETTINGS)
    counts = audit.paper_refutations()
    assert {k: counts[k] for k in ("claims", "robust", "reading-dependent", "not-assessed")} \
        == {"claims": 1, "robust": 1, "reading-dependent": 0, "not-assessed": 0}
    assert counts["by_scenario"] == {"toy": {"claims": 1, "robust": 1, "reading-dependent": 0,
                                             "not-assessed": 0}}


@pytest.mark.parametrize("baseline, statuses, expected", [
    ("REFUTED", [], "robust"),
    ("REFUTED", ["REFUTED", "REFUTED"], "robust"),
    ("REFUTED", ["REFUTED", "NOT_REFUTED"], "reading-dependent"),
    ("REFUTED", ["not-assessed", "NOT_REFUTED"], "reading-dependent"),
    ("REFUTED", ["REFUTED", "not-assessed"], "not-assessed"),
    ("ERROR", ["REFUTED"], "not-assessed"),
    ("INCONCLUSIVE", [], "not-assessed"),
])
def test_judge(baseline, statuses, expected):
    outcomes = [ReadingOutcome("a", f"r{i}", s) for i, s in enumerate(statuses)]
    assert judge(baseline, ("a",) if statuses else (), outcomes).status == expected


def test_the_pass_safety_limit_leaves_reruns_not_assessed_and_exits_3():
    s = loads_scenario(SCENARIO)
    audit = run_claims([collected(reads_dt_same, id="t.same")], {"toy": s},
                       SETTINGS.replace(sensitivity_max_s=1e-9))
    r = audit.claims[0].results[0].robustness
    assert r.status == "not-assessed"
    assert "stopped by the safety time limit" in r.reason and "overloaded" in r.reason
    assert audit.sensitivity["reruns_safety_stopped"] >= 1
    assert audit.safety_stops()[-1].endswith("sensitivity re-run" + "s" * (
        audit.sensitivity["reruns_safety_stopped"] != 1))
    assert audit.exit_code("never") == 3


def test_a_rerun_stopped_by_its_safety_limit_is_not_assessed_not_inconclusive():
    s = loads_scenario(SCENARIO)

    def slow_under_a_reading(ctx):
        if ctx.scenario.sim.dt != s.sim.dt:
            time.sleep(5)
        return Verdict.proved("fine")

    audit = run_claims([collected(slow_under_a_reading, id="t.slow")], {"toy": s},
                       SETTINGS.replace(sensitivity_run_limit_s=0.2))
    r = audit.claims[0].results[0].robustness
    assert r.status == "not-assessed" and "stopped by the safety time limit" in r.reason
    assert audit.sensitivity["reruns_safety_stopped"] >= 1
    assert audit.exit_code("never") == 3


def test_a_scenario_without_readings_says_there_was_nothing_to_vary():
    s = loads_scenario('name = "plain"\nassumptions = ["no choice left open"]\n')
    audit = run_claims([collected(reads_dt_same, id="t.same")], {"plain": s}, SETTINGS)
    r = audit.claims[0].results[0].robustness
    assert r.status == "robust" and "nothing to vary" in r.reason


def test_a_reading_under_which_the_claim_does_not_apply_is_not_assessed_with_the_reason():
    text = '''name = "wood"

[[trees]]
center = [0.5, 0.5]

[[assumptions]]
id = "layout"
text = "one tree"
readings = [
    { name = "one", set = { trees = [{ center = [0.5, 0.5], radius = 0.05 }] } },
    { name = "none", set = { trees = [] } },
]
'''

    def reads_trees(ctx):
        return Verdict.proved(f"{len(ctx.scenario.trees)} tree")

    spec = ClaimSpec("t.trees", "§t", "s", needs=("trees",))
    claim_ = CollectedClaim(spec=spec, func=reads_trees, path=Path("/x/claim_t.py"), builtin=True)
    audit = run_claims([claim_], {"wood": loads_scenario(text)}, SETTINGS)
    r = audit.claims[0].results[0].robustness
    (o,) = r.readings
    assert (o.reading, o.status) == ("none", "not-assessed")
    assert "does not apply" in o.note and "needs trees" in o.note


def test_keys_the_census_leaves_uncovered_are_recorded_unless_the_claim_names_them():
    def reads_seed(ctx):
        _ = ctx.scenario.sim.dt, ctx.scenario.sim.seed
        return Verdict.proved("read dt and seed")

    def chooses_seed(ctx):
        _ = ctx.scenario.sim.seed
        return Verdict.proved("picked its own seed",
                              evidence={"choices": {"sim.seed": "the claim's own seed 3"}})

    s = loads_scenario(SCENARIO)
    audit = run_claims([collected(reads_seed, id="t.seed"), collected(chooses_seed, id="t.own")],
                       {"toy": s}, SETTINGS)
    seed, own = (o.results[0].robustness for o in audit.claims)
    assert seed.undeclared == ("sim.seed",)  # sim.dt is the "step" assumption's
    assert seed.to_json_dict()["undeclared"] == ["sim.seed"]
    assert own.undeclared == ()
