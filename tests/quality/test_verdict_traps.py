"""Traps a verdict on the paper's presets can fall into, each pinned by a test.

A verdict that rests on an apfcheck choice, a degenerate witness, a re-check that shares the
finder's code, a premise that fails, a headline that miscounts.  Claims run through the runner
(so witnesses are re-validated) on the quick budget; runs are shared between tests of the same
claim.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from apfcheck.claims import collect_claims, run_claims
from apfcheck.claims.verdict import Status
from apfcheck.scenario import load_scenario
from apfcheck.settings import get_profile

PROOFS = Path(__file__).resolve().parents[2] / "proofs"


@functools.lru_cache(maxsize=1)
def _claims():
    return {c.spec.id: c for c in collect_claims([PROOFS], include_builtin=False)}


@functools.cache
def _outcome(claim_id: str, scenario: str):
    scenarios = {name: load_scenario(name) for name in ("paper", "paper-code")}
    audit = run_claims([_claims()[claim_id]], {scenario: scenarios[scenario]},
                       get_profile("quick"))
    (outcome,) = audit.claims
    return outcome


def _result(claim_id: str, scenario: str):
    (result,) = _outcome(claim_id, scenario).results
    return result


def _trajectory_checks(result):
    for outcome in (result, result.corrected):
        if outcome is not None and outcome.witness is not None \
                and outcome.witness.kind == "trajectory":
            yield outcome


def test_nearest_fire_is_not_refuted_by_apfcheck_cap_alone():
    # The headline keeps the preset's own rule (test_nearest_fire_headline_runs_...): a refutation
    # that rests on apfcheck's capped reading is labelled reading-dependent, not robust.
    r = _result("sim.nearest-fire", "paper")
    assert r.evidence["allocation_reading"] == "nearest-energy"
    if r.status is Status.REFUTED:
        assert r.robustness.status == "reading-dependent"
        assert any(o.assumption == "allocation" and o.reading == "nearest"
                   and o.status != "REFUTED" for o in r.robustness.readings)
    assert "cap is apfcheck's" in r.corrected.statement


@pytest.mark.parametrize("claim_id", ["energy.never-depleted", "sim.no-tree-collisions"])
def test_idle_rule_is_labelled_where_it_drives_the_verdict(claim_id):
    r = _result(claim_id, "paper")
    assert r.status is Status.REFUTED
    idle = r.evidence["idle_rule"]
    assert idle["assumption"] == "sim.idle" and idle["drives_verdict"] is True
    assert "sim.idle" in r.message


@pytest.mark.parametrize("claim_id", ["thm1.hypotheses", "thm3.hypotheses"])
def test_hypotheses_report_both_domains_with_one_convention(claim_id):
    r = _result(claim_id, "paper")
    assert set(r.evidence["domains"]) == {"free space", "whole domain"}
    assert r.message.startswith("free space")
    assert r.evidence["domains"]["whole domain"]["status"] == "REFUTED"
    assert r.corrected.statement.startswith("Sub-result, whole domain")


def test_regularity_states_c1_and_c2_is_a_finding():
    r = _result("model.regularity", "paper")
    assert r.status is Status.PROVED
    assert "continuously differentiable" in _claims()["model.regularity"].spec.statement
    for finding in ("model.hessian-jump", "eq24.equilibrium-solutions"):
        spec = _claims()[finding].spec
        assert getattr(spec, "kind", "finding") == "finding"
        assert spec.statement.startswith("apfcheck finding")


def test_energy_model_is_decided_from_eq26_whatever_the_costs():
    import dataclasses

    from apfcheck.claims.spec import ClaimContext

    s = load_scenario("paper")
    costly = dataclasses.replace(s, energy=dataclasses.replace(
        s.energy, distance_cost=0.01, obstacle_cost=0.01, extinguish_cost=0.01))
    fn = _claims()["energy.model-consistency"].func
    v = fn(ClaimContext(scenario=costly, settings=get_profile("quick"),
                        scenarios={"paper": costly}))
    assert v.status is Status.REFUTED
    w = v.witness
    assert w.recheck(w).ok
    tampered = dataclasses.replace(w, data={**w.data, "variables": {
        **w.data["variables"], "busy_robot": {**w.data["variables"]["busy_robot"], "t": 2000}}})
    assert not w.recheck(tampered).ok


def test_liveness_witness_is_an_exact_rest_point_and_says_it_is_non_generic():
    # paper-code: no robot-robot repulsion, so its own APF nominal has the rest point.
    r = _result("cbf.liveness", "paper-code")
    assert r.status is Status.REFUTED
    v = r.witness.data["variables"]
    assert v["h"] == "0" and v["kkt_rest"] is True
    pert = v["perturbation"]
    assert pert["jitters"] >= 16 and pert["size"] >= 1e-3
    if pert["still_at_rest"] == 0:
        assert "non-generic (measure-zero)" in r.message
    assert r.corrected.status is Status.PROVED and "h = 0" in r.corrected.statement


def test_slow_passage_near_a_saddle_is_not_an_arrival():
    from apfcheck.equilibria.basins import basins

    s = load_scenario("paper")
    goal = tuple(s.fires[1].center)
    bm = basins(s, goal, n=11, max_steps=3000)
    iy, ix = int(np.argmin(np.abs(bm.y - 0.2))), int(np.argmin(np.abs(bm.x + 0.6)))
    assert bm.labels[iy, ix] in bm.stats["goal_labels"]
    assert bm.goal_fraction == 1.0


@pytest.mark.parametrize("scenario", ["paper", "paper-code"])
def test_convergence_witness_is_strongest_and_in_free_space(scenario):
    from apfcheck.equilibria.grid import free_mask

    r = _result("thm1.convergence", scenario)
    assert r.status is Status.REFUTED
    point = np.asarray([r.witness.data["point"]])
    if "ring" not in r.witness.data:
        assert free_mask(load_scenario(scenario), point)[0]
    rank = r.evidence["witness_rank"]
    assert rank in ("false minimum", "ring of minima", "trapping saddle", "measure-zero saddle")
    if rank == "measure-zero saddle":
        assert "measure-zero" in r.message
    else:
        assert r.evidence["witness_trapped_fraction"] > 0


@pytest.mark.parametrize("claim_id", ["energy.never-depleted", "sim.return-to-charge",
                                      "sim.no-tree-collisions", "thm2.collision-avoidance"])
def test_trajectory_witnesses_are_replayed_by_independent_code(claim_id):
    checked = list(_trajectory_checks(_result(claim_id, "paper")))
    assert checked
    for outcome in checked:
        assert outcome.revalidation.ok
        assert outcome.revalidation.shares_code_with_finder is False
        assert "reference stepper" in outcome.revalidation.method


def test_forward_invariance_names_the_lemma_and_its_hypotheses():
    r = _result("cbf.forward-invariance", "paper")
    assert r.evidence["basis"] == "lemma"
    hyps = " ".join(r.evidence["lemma_hypotheses"])
    assert "locally Lipschitz" in hyps and "exists" in hyps


def test_paper_vs_code_rows_are_text_against_code():
    r = _result("paper-vs-code", "paper-code")
    rows = {row["aspect"]: row for row in r.evidence["rows"]}
    assert rows["fire positions"]["status"] == "text silent"
    assert rows["tree positions"]["status"] == "text silent"
    assert {row["status"] for row in rows.values()} <= {"agree", "differ", "text silent",
                                                        "text ambiguous"}
    assert all("text_source" in row for row in rows.values())


def test_theorem2_is_a_continuous_time_verdict():
    r = _result("thm2.collision-avoidance", "paper")
    assert r.status is Status.PROVED
    assert r.evidence["pair_term_limit_at_contact"] == "oo"
    assert r.corrected.statement.startswith("Sampled-data sub-result")
    assert r.corrected.evidence["search_budget"]["episodes"] > 1
    # paper-code has no robot-robot repulsion: the theorem's premise fails there.
    code = _outcome("thm2.collision-avoidance", "paper-code")
    assert code.results == ()
    assert code.not_applicable_for("paper-code").reason.startswith("premise fails:")


def test_ring_arrival_is_not_called_reaching_the_goal():
    from apfcheck.equilibria.basins import basins

    s = load_scenario("paper-code")
    bm = basins(s, tuple(s.fires[2].center), n=9, max_steps=2000)
    assert "pole" in bm.stats["goal_fraction_means"]
    assert "ring" in bm.stats["goal_fraction_means"]


# The published script's own scoring rules --------------------------------------------------------
SCRIPT_TRACE = Path(__file__).resolve().parents[1] / "data" / "script_trace.npz"
#: The script's events in its own log: (main-loop iteration from 0, kind, fire or robot).
SCRIPT_EVENTS = [(641, "fire_out", 0), (1200, "low_battery", 3), (1425, "recharge", 3),
                 (1605, "fire_out", 1), (2274, "fire_out", 2)]


def _script_events(result):
    return [(e.step - 1, e.kind, e.detail["fire"] if e.kind == "fire_out" else e.robots[0])
            for e in result.events]


def test_paper_code_scores_the_scripts_own_trajectory_as_the_script_does():
    from apfcheck.scenario import dumps_scenario, loads_scenario
    from apfcheck.sim.recorded import read_trajectory, score_trajectory

    trace = read_trajectory(SCRIPT_TRACE)
    code = load_scenario("paper-code")
    assert _script_events(score_trajectory(code, trace)) == SCRIPT_EVENTS
    # The rules are scenario keys, not the preset's name: a renamed copy scores the same ...
    renamed = loads_scenario(dumps_scenario(code).replace('name = "paper-code"',
                                                          'name = "renamed"', 1))
    assert _script_events(score_trajectory(renamed, trace)) == SCRIPT_EVENTS
    # ... and the paper's readings of the three keys put fire 2 out 49 steps early.
    text = dumps_scenario(code)
    for key, script, paper in (("burn", '"current"', '"every"'),
                               ("zone_test", '"pre-step"', '"post-step"'),
                               ("recharge_order", '"after-fires"', '"before-fires"')):
        text = text.replace(f"{key} = {script}", f"{key} = {paper}", 1)
    fire2 = score_trajectory(loads_scenario(text), trace).fires_out_step[1] - 1
    assert fire2 == 1605 - 49


def test_robotarium_engine_closed_loop_is_within_1_percent_of_the_script():
    import dataclasses

    from apfcheck.sim import simulate
    from apfcheck.sim.robotarium_engine import rps_available

    if not rps_available():
        pytest.skip("the Robotarium simulator (rps) is not installed")
    # Closed loop this is as close as rounding allows, not a guarantee: moving one start
    # coordinate by one ulp (8 runs) put fire 1 out -0.3 % to +2.3 % from the script's step
    # and fire 2 -0.2 % to +1.4 %, so a rounding-level change to the kernels' force can move
    # this run out of the 1 % band without any rule being wrong (the replay test above is the
    # exact check).
    code = load_scenario("paper-code")
    # The script's logged run was made on PyPI's rps, whose step does no wheel round trip.
    pypi = dataclasses.replace(code, robots=dataclasses.replace(code.robots,
                                                                wheel_round_trip=False))
    r = simulate(pypi, record=False, engine="robotarium")
    got = [x - code.sim.startup_steps - 1 for x in r.fires_out_step]
    want = [it for it, kind, _ in SCRIPT_EVENTS if kind == "fire_out"]
    assert all(abs(g - w) <= 0.01 * w for g, w in zip(got, want, strict=True)), (got, want)


# Rings across the arena edge ---------------------------------------------------------------------
def test_ring_across_the_arena_edge_is_listed_on_a_domain_that_holds_it():
    # Paper-code's fire 1 ring (r ~ 0.209 around (-0.8, 0.5)) crosses x = -1, so on the arena
    # alone the winding along its boundary meets zeros of grad U and the listing is never
    # complete. The domain is the arena joined with a square that holds the whole ring.
    r = _result("eq24.equilibrium-solutions", "paper-code")
    assert r.status is Status.PROVED
    goals = {g["goal"]: g for g in r.evidence["goals"]}
    assert set(goals) == {"fire:1", "fire:2", "fire:3", "dock"}
    assert all(g["complete"] and g["boundary_winding"] == g["index_sum"] for g in goals.values())
    fire1 = goals["fire:1"]
    (ring,) = [cp for cp in fire1["critical_points"] if "ring_radius" in cp]
    (cx, cy), rad = ring["ring_center"], ring["ring_radius"]
    arena, square = fire1["domain"]
    assert arena == list(load_scenario("paper-code").arena.bounds) and cx - rad < arena[0]
    assert square[0] < cx - rad and cx + rad < square[1]
    assert square[2] < cy - rad and cy + rad < square[3]
    assert any("cross the arena's edge" in n for n in fire1["notes"])
    assert "fire:1 listed on the arena joined with a square" in r.message
    # The other rings lie inside the arena: their domain is the arena alone.
    assert all("domain" not in g for k, g in goals.items() if k != "fire:1")


# Premises ----------------------------------------------------------------------------------------
def test_a_theorem_whose_premise_fails_is_not_applicable_not_refuted():
    outcome = _outcome("thm2.collision-avoidance", "paper-code")
    assert outcome.results == ()  # neither REFUTED nor any other verdict: nothing to count
    na = outcome.not_applicable_for("paper-code")
    assert na.reason.startswith("premise fails: ") and "eq. (6)" in na.premise
    assert "robots_repel = false" in na.reason
    # What keeps the script's robots apart is its barrier certificate, and it is on record.
    own = na.evidence["own_episodes"]
    assert own["holds"] is True and own["min_margin_above_contact"] > 0.07
    assert na.to_json_dict()["premise"] == na.premise
    # The missing repulsion itself is a finding of paper-vs-code.
    pvc = _result("paper-vs-code", "paper-code")
    (failing,) = pvc.evidence["premises_failing_in_code"]
    assert failing["aspect"] == "what repels" and "Theorem 2" in failing["note"]
    assert "Theorem 2's premise fails" in pvc.message


# The scenario, not a stand-in --------------------------------------------------------------------
def test_liveness_uses_the_scenarios_own_nominal_and_goals():
    from apfcheck.equilibria.grid import free_mask

    paper = _result("cbf.liveness", "paper")
    # Robots repel in paper: at h = 0 its nominal pushes the pair apart, so no rest point.
    assert paper.status is not Status.REFUTED
    assert "scenario's own APF nominal" in paper.evidence["nominal"]
    swap = paper.evidence["scenario_swap"]
    assert swap["kkt_rest"] is False and swap["lambda_float"] < 0
    # The verdict does not hang on alpha (at h = 0 the pair row is a.u >= 0 for every alpha).
    assert all(o.status == paper.status.value for o in paper.robustness.readings
               if o.assumption == "cbf-alpha")
    code = _result("cbf.liveness", "paper-code")
    assert code.status is Status.REFUTED and "for every alpha" in code.message
    v = code.witness.data["variables"]
    assert "dock" in v["goal_labels"]
    assert free_mask(load_scenario("paper-code"), np.asarray(v["positions"])).all()


def test_nearest_fire_headline_runs_the_presets_own_allocation():
    for scenario in ("paper", "paper-code"):
        r = _result("sim.nearest-fire", scenario)
        assert r.evidence["allocation_reading"] == load_scenario(scenario).sim.allocation
    r = _result("sim.nearest-fire", "paper")
    # Its own rule does not send robot 1 to its nearest fire: the headline says so.
    assert r.status is Status.REFUTED and r.witness.data["robots"] == [0]
    assert r.evidence["other_allocation_readings"] == ["nearest"]


def test_a_goal_that_is_a_pole_is_not_a_minimum():
    r = _result("potential.goal-minimum", "paper-code")
    assert r.status is not Status.PROVED
    assert "pole" in r.message and "not a minimum" in r.message
    assert r.revalidation.ok and "+inf" in r.revalidation.detail
    s = load_scenario("paper-code")
    c = r.corrected
    assert c.status is Status.PROVED and "ring" in c.statement
    for k, fire in enumerate(s.fires):
        ring = c.evidence["rings"][f"fire {k + 1}"]
        assert ring["radius_enclosure"][1] < fire.radius == ring["extinguishing_radius"]
    assert _result("potential.goal-minimum", "paper").status is Status.PROVED


def test_lasalle_witness_lies_in_the_free_space():
    from apfcheck.equilibria.grid import free_mask

    r = _result("lasalle.invariant-set", "paper-code")
    assert r.status is Status.REFUTED
    # Today's saddle (-0.273108, 0.275156) is 0.0875 from trees 2 and 3, inside 0.105.
    assert free_mask(load_scenario("paper-code"), np.asarray([r.witness.data["point"]]))[0]
    assert r.evidence["witness_in_free_space"] is True


# Reproducible witness values ---------------------------------------------------------------------
def test_trajectory_messages_quote_the_replayed_value_and_mark_chaos():
    r = _result("sim.no-tree-collisions", "paper")
    assert "on the independent replay" in r.message  # not the finder's own number
    w = r.witness.data
    assert f"gap {w['replay_value']:.4g} on the independent replay" in r.message
    # The finder's -0.01837 and the replay's -0.00136 differ: chaotic, both values stated.
    assert abs(w["finder_value"] - w["replay_value"]) > w["replay_tolerance"]
    assert w["chaotic"] is True and "chaotic witness" in r.message
    assert f"{w['finder_value']:.6g}" in r.message and f"{w['replay_value']:.6g}" in r.message
    assert r.revalidation.ok and r.revalidation.detail.startswith("chaotic witness")
    # A witness the replay reproduces to the digit is confirmed, not marked.
    sampled = _result("thm2.collision-avoidance", "paper").corrected
    assert sampled.witness.data["chaotic"] is False
    assert f"{sampled.witness.data['replay_value']:.4g}" in sampled.message
    assert "chaotic" not in sampled.revalidation.detail


# The census of every choice, honest counts, corrected statements that say something.

FOREST7 = str(Path(__file__).resolve().parents[1] / "cli" / "data" / "forest7.toml")


@functools.cache
def _plain_result(claim_id: str, scenario):
    """One claim on one scenario (a preset name or a Scenario), without the sensitivity pass."""
    s = load_scenario(scenario) if isinstance(scenario, str) else scenario
    audit = run_claims([_claims()[claim_id]], {s.name: s},
                       get_profile("quick").replace(sensitivity_runs=0))
    results = list(audit.results())
    return results[0] if results else None


@pytest.mark.parametrize("ref", ["paper", "paper-code", FOREST7])
def test_every_key_a_check_can_read_is_fixed_by_the_text_or_declared(ref):
    from apfcheck.scenario.census import census
    from apfcheck.scenario.model import scenario_keys
    from apfcheck.scenario.tracing import _all_keys

    s = load_scenario(ref)
    # The census spans every key tracing can record, so no read key can escape it.
    assert _all_keys(s) == set(scenario_keys())
    assert census(s).uncovered == ()


def test_the_known_choices_are_declared_with_readings_that_cite_the_text():
    s = load_scenario("paper")

    def readings_of(key):
        return {dict(r.overrides)[key]: r for a in s.assumptions for r in a.readings
                if key in dict(r.overrides)}

    assert all("§" in r.cites for a in s.assumptions for r in a.readings)
    # rho = ||q - q_o|| is explicit: no reading, a labelled variant instead.
    assert readings_of("potential.distance") == {}
    assert [v.name for v in s.variants] == ["surface"]
    assert set(readings_of("cbf.variant")) == {"centralised", "per-robot"}
    assert set(readings_of("sim.stop_when_fires_out")) == {False, True}
    costly = [r for r in readings_of("energy.distance_cost").values()
              if all(dict(r.overrides)[k] > 0 for k in
                     ("energy.distance_cost", "energy.obstacle_cost", "energy.extinguish_cost"))]
    assert costly and "§1.2" in costly[0].cites
    smaller = [r for v, r in readings_of("robots.radius").items()
               if v < min(t.radius for t in s.trees)]
    assert smaller and "§1.1" in smaller[0].cites
    # The checks are the forest's, which the text fixes; robots that leave it are reported.
    assert s.checks.bounds == s.arena.bounds == (-1.0, 1.0, -1.0, 1.0)
    exits = _plain_result("sim.fires-extinguished", "paper").evidence["forest_exits"]
    assert exits["left_forest"] is True and exits["deepest_exit"] > 0


def test_the_per_robot_qp_of_section_2_6_lets_robots_into_contact_on_paper():
    from apfcheck.scenario import apply_reading
    from apfcheck.sim import simulate

    s = load_scenario("paper")
    (per_robot,) = [r for r in s.assumption("cbf-qp").readings if r.name == "per-robot"]
    mins = {}
    for scenario in (s, apply_reading(s, per_robot)):
        r = simulate(scenario, filter="cbf", record=True)
        p = r.positions
        i, j = np.triu_indices(p.shape[1], 1)
        h = ((p[:, i] - p[:, j]) ** 2).sum(-1) - s.cbf_d_min ** 2
        mins[scenario.cbf.variant] = float(h[1:].min())
    assert mins["centralised"] >= 0 > mins["per-robot"]


def test_theorem2_rests_on_the_simulators_own_gradient_segment_by_segment():
    import itertools
    import math

    r = _result("thm2.collision-avoidance", "paper")
    assert r.status is Status.PROVED
    ev = r.evidence
    # The decisive step, proved symbolically: the kernel's command is -dJ/dq_i, pairs once
    # (not the chain rule dU/dt = -||grad U||^2 at probe points, true of any C^1 U).
    ident = ev["command_identity"]
    assert ident["holds"] is True and ident["failures"] is None
    assert ident["branches_proved"] == ident["branches"] == 5 * (1 + 2 + 4)
    assert "each pair once" in ident["statement"] and "no probe points" in ident["method"]
    assert not any("probe" in key for key in ev)
    # The bound segment by segment, between the goal switches of the preset's episode.
    rows = ev["segments"]
    assert rows[0]["start_step"] == 0 and rows[-1]["end_step"] == 3000
    assert all(a["end_step"] == b["start_step"] for a, b in itertools.pairwise(rows))
    k, rho0, two_r = 0.3, 0.2, 2 * 0.055
    for row in rows:
        assert set(row) >= {"start_step", "end_step", "goals", "J_at_start",
                            "pair_distance_bound", "bodies_apart"}
        if row["pair_distance_bound"] is not None:
            bound = 1 / (1 / rho0 + math.sqrt(2 * row["J_at_start"] / k))
            assert row["pair_distance_bound"] == pytest.approx(bound, rel=1e-12)
            if row["bodies_apart"]:
                assert row["pair_distance_bound"] >= two_r
    # Fire 1 goes out at step 497: the new goals raise J there, and the bound no longer keeps
    # the bodies apart; the first segment's does.
    fire1 = rows[1]
    assert fire1["start_step"] == 497 and fire1["J_jump_at_switch"] > 1
    assert fire1["bodies_apart"] is False and rows[0]["bodies_apart"] is True
    assert ev["segments_bodies_apart"] == sum(row["bodies_apart"] for row in rows)
    assert 0 < ev["segments_bodies_apart"] < len(rows)
    assert f"{len(rows)} segments between goal switches" in r.message
    # Tree bodies can be entered: the poles sit at the tree centres.
    assert "can be entered" in ev["tree_entry"] and "centre" in ev["tree_entry"]
    assert "Tree bodies can be entered" in r.message
    # The paper's step (rho_dot > 0 near contact) is invalid; the verdict rests on another.
    assert ev["paper_step_rho_dot"].startswith("invalid")
    assert ev["rho_dot_counterexample"]["rho_12_dot"] < 0
    assert ev["rho_dot_counterexample"]["limit_eps_to_0"] == "-oo"
    assert "(rho_dot > 0 near contact) is invalid" in r.message
    assert "energy/level-set argument" in r.message
    # The sampled-data sub-result is kept as it was.
    assert r.corrected.statement.startswith("Sampled-data sub-result")


def test_the_headline_counts_distinct_claims_and_every_rerun_without_a_verdict():
    from apfcheck.claims import AuditResult, ClaimOutcome, ClaimResult, ClaimSpec
    from apfcheck.claims.robustness import ReadingOutcome, Robustness
    from apfcheck.report.robustness import paper_refutations_line

    def result(scenario, status, *readings):
        return ClaimResult(scenario, Status.REFUTED, "refuted",
                           robustness=Robustness(status, tuple(readings), ("a",),
                                                 baseline="REFUTED"))

    same = ReadingOutcome("a", "other", "REFUTED")
    flip = ReadingOutcome("a", "other", "NOT_REFUTED")
    crash = ReadingOutcome("b", "seed-7", "not-assessed",
                           note="ERROR: witness failed re-validation: replay drifted")
    algebra = ClaimOutcome(ClaimSpec("eq.algebra", "§1", "an identity", scenarios="any"),
                           (result("paper", "robust", same), result("code", "robust", same)))
    run = ClaimOutcome(ClaimSpec("sim.run", "§3", "a run", scenarios="any"),
                       (result("paper", "reading-dependent", flip, crash),))
    audit = AuditResult("0.1.0", "quick", 1, ("paper", "code"), (algebra, run), None)
    counts = audit.paper_refutations()
    # Two claims, not three results: the same algebra on two presets is one refuted claim.
    assert (counts["claims"], counts["robust"], counts["reading-dependent"]) == (2, 1, 1)
    assert counts["by_scenario"]["paper"]["claims"] == 2
    # The ERROR re-run is not assessed, although its result is labelled reading-dependent.
    assert counts["reruns"] == {"total": 4, "not_assessed": 1, "error": 1}
    line = paper_refutations_line(audit)
    assert line.startswith("2 claims of the paper refuted, each counted once")
    assert "1 of the 4 re-runs behind them gave no verdict (1 ended in ERROR)" in line


def _family_member():
    """The paper preset with every number a corrected statement could depend on moved."""
    import dataclasses as dc

    from apfcheck.scenario import Tree, dumps_scenario, loads_scenario

    s = load_scenario("paper")
    moved = dc.replace(
        s, name="paper-moved",
        potential=dc.replace(s.potential, k_att=1.5, k_rep=0.4, rho0=0.22),
        trees=(Tree((0.2, -0.25), 0.06), Tree((-0.3, 0.05), 0.05)),
        robots=dc.replace(s.robots, radius=0.045, battery=(90.0, 80.0, 70.0, 45.0, 60.0)),
        energy=dc.replace(s.energy, decay_per_step=0.03, reference=30.0),
        cbf=dc.replace(s.cbf, alpha=0.8, d_min=0.1),
        sim=dc.replace(s.sim, seed=3, steps=2500))
    return loads_scenario(dumps_scenario(moved))


def _content(result):
    c = result.corrected
    return (c.statement, c.status, c.message, repr(sorted(c.evidence.items())))


def test_no_corrected_statement_holds_alike_for_every_scenario_of_the_family():
    """A corrected statement whose verdict, message and evidence come out the same on every
    member of the family (the presets and a paper with its numbers moved) reads nothing of the
    scenario: it restates a definition (dE/dL = -c_L, p_dot - u = 0), not a finding."""
    holding = (Status.PROVED, Status.NOT_REFUTED)
    moved = _family_member()
    flagged = []
    for claim_id in sorted(_claims()):
        # Cheapest members first; stop as soon as one differs (or does not hold).
        seen = []
        for member in ("paper", moved, "paper-code"):
            r = _plain_result(claim_id, member)
            if r is None or r.corrected is None:
                continue  # the claim, or its corrected statement, is not made there
            seen.append(r)
            if r.corrected.status not in holding or _content(r) != _content(seen[0]):
                break
        else:
            if len(seen) >= 2:
                flagged.append(f"{claim_id}: {seen[0].corrected.statement[:80]}")
    assert flagged == []


@pytest.mark.parametrize("claim_id", ["energy.model-consistency", "unicycle.lyapunov-decrease",
                                      "energy.never-depleted"])
def test_a_refutation_without_a_corrected_statement_says_why(claim_id):
    r = _plain_result(claim_id, "paper")
    assert r.status is Status.REFUTED and r.corrected is None
    assert "for every scenario" in r.evidence["corrected_omitted"]
