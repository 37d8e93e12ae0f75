"""The sampled-data CBF trap: with Euler steps, the §2.6 barrier row keeps h >= 0 only while
alpha * dt <= 1.  ``cbf.sampled-safety`` must refute it past that line with a trajectory
witness that an independent replay confirms, and must not refute it on the safe side.

Two robots run head-on for the same fire, without robot-robot repulsion in the potential, so
only the filter keeps them apart; 40 steps are enough for the first violation (step 5).
"""

from __future__ import annotations

import dataclasses
import functools
import re
from pathlib import Path

import pytest

from apfcheck.claims import collect_claims, run_claims
from apfcheck.claims.verdict import Status
from apfcheck.scenario import dumps_scenario, loads_scenario
from apfcheck.settings import get_profile

PROOFS = Path(__file__).resolve().parents[2] / "proofs" / "claim_s3_simulation.py"

#: Two single integrators, one fire between them, no filter of their own (the claim puts the
#: §2.6 linear CBF in the loop), d_min = two robot radii = 0.11; sim.dt and cbf.alpha are set
#: per test.
_HEAD_ON_FILE = Path(__file__).resolve().parents[1] / "cli" / "data" / "head_on.toml"
HEAD_ON = (_HEAD_ON_FILE.read_text(encoding="utf-8")
           .replace("dt = 1.0", "dt = {dt}").replace("alpha = 1.0", "alpha = {alpha}"))


@functools.lru_cache(maxsize=1)
def _claim():
    (c,) = [c for c in collect_claims([PROOFS], include_builtin=False)
            if c.spec.id == "cbf.sampled-safety"]
    return c


@functools.cache
def _result(alpha: float, dt: float):
    s = loads_scenario(HEAD_ON.format(alpha=alpha, dt=dt))
    audit = run_claims([_claim()], {s.name: s}, get_profile("quick"))
    (result,) = list(audit.results())
    return result


def test_alpha_dt_above_one_is_refuted_with_a_replayed_witness():
    r = _result(2.0, 1.0)
    assert r.status is Status.REFUTED
    assert r.evidence["alpha_dt"] == 2.0 and r.evidence["min_h"] < -1e-3
    assert r.evidence["filter"] == "cbf" and "added" in r.evidence["filter_origin"]
    w = r.witness
    assert w.kind == "trajectory" and w.data["robots"] == [0, 1] and w.data["step"] == 5
    assert w.data["h"] < 0 and w.data["d_min"] == pytest.approx(0.11)
    # The witness scenario carries the filter and its starts: it replays on its own.
    s = loads_scenario(w.data["scenario_toml"])
    assert s.sim.filter == "cbf" and s.robots.positions is not None
    assert r.revalidation.ok and r.revalidation.shares_code_with_finder is False
    assert "reference stepper" in r.revalidation.method
    h = float(re.search(r"d_min\^2 = (\S+)", r.revalidation.detail).group(1))
    assert h == pytest.approx(w.data["h"], abs=1e-5)
    # The corrected statement is the symbolic condition alpha * dt <= 1, proved by SymPy.
    assert r.corrected.status is Status.PROVED
    assert "alpha * dt <= 1" in r.corrected.statement and "fails" in r.corrected.statement


def _tampered(w, **changes):
    return dataclasses.replace(w, data={**w.data, **changes})


def test_a_tampered_witness_fails_its_recheck():
    w = _result(2.0, 1.0).witness
    assert w.recheck(w).ok
    safe = dataclasses.replace(s := loads_scenario(w.data["scenario_toml"]),
                               cbf=dataclasses.replace(s.cbf, alpha=0.5))
    # The same starts under alpha * dt = 0.5: the replay keeps h >= 0, so no confirmation.
    assert not w.recheck(_tampered(w, scenario_toml=dumps_scenario(safe))).ok
    # A witness that claims a larger safety distance than its filter enforces is rejected.
    assert not w.recheck(_tampered(w, d_min=0.2)).ok
    # ... and so is one whose scenario runs no filter at all.
    bare = dataclasses.replace(s, sim=dataclasses.replace(s.sim, filter="none"))
    assert not w.recheck(_tampered(w, scenario_toml=dumps_scenario(bare))).ok


def test_alpha_dt_below_one_is_not_refuted_with_its_budget():
    r = _result(0.5, 1.0)
    assert r.status is Status.NOT_REFUTED
    assert r.evidence["alpha_dt"] == 0.5 and r.evidence["min_h"] >= 0
    assert r.evidence["violating_steps"] == 0
    budget = r.evidence["search_budget"]
    assert budget["episodes"] == 1 and budget["steps"] == 40 and budget["filter"] == "cbf"


def test_unicycles_without_the_robotarium_filter_are_inconclusive():
    s = loads_scenario(HEAD_ON.format(alpha=0.5, dt=1.0).replace(
        "max_speed = 0.1", 'max_speed = 0.1\ndynamics = "unicycle"'))
    assert (s.robots.dynamics, s.sim.filter) == ("unicycle", "none")
    audit = run_claims([_claim()], {s.name: s}, get_profile("quick"))
    (r,) = list(audit.results())
    assert r.status is Status.INCONCLUSIVE
    assert "unicycles" in r.evidence["reason"]


def test_the_robotarium_corrected_statement_is_proved_only_for_single_integrators():
    # (No small Robotarium-filtered loop was found that breaks h >= 0, so the corrected
    # statement a refutation would carry is checked on its own.)
    from apfcheck.proofs.claim_s3_simulation import _cubic_corrected

    s = loads_scenario(HEAD_ON.format(alpha=1.0, dt=1.0))
    assert _cubic_corrected(s, 1.0).verdict.status is Status.PROVED
    uni = dataclasses.replace(s, robots=dataclasses.replace(s.robots, dynamics="unicycle"))
    c = _cubic_corrected(uni, 1.0)
    assert c.verdict.status is Status.INCONCLUSIVE and "wheel cap" in c.verdict.message


def _inside(d_min: float, steps: int):
    # Bodies 0.15 apart (no overlap, a valid scenario) but a larger safety distance d_min.
    return loads_scenario(HEAD_ON.format(alpha=0.5, dt=1.0).replace(
        "[[-0.5, 0.0], [0.5, 0.02]]", "[[-0.075, 0.0], [0.075, 0.0]]").replace(
        "steps = 40", f"steps = {steps}") + f"d_min = {d_min}\n")


def _one(s):
    audit = run_claims([_claim()], {s.name: s}, get_profile("quick"))
    (r,) = list(audit.results())
    return r


def test_starts_inside_d_min_are_checked_from_the_step_the_system_enters_the_safe_set():
    r = _one(_inside(0.2, 40))
    # The filter pushes the pair out to d_min first; forward invariance is judged from there.
    assert r.status is Status.NOT_REFUTED
    assert r.evidence["start_min_h"] < 0 and r.evidence["checked_from_step"] > 0
    assert r.evidence["min_h"] >= -1e-9 and "so the check runs from step" in r.message


def test_a_system_that_never_enters_the_safe_set_is_inconclusive_and_says_so():
    # One step of at most 0.1 per robot cannot take the pair from 0.15 to 0.5 apart.
    r = _one(_inside(0.5, 1))
    assert r.status is Status.INCONCLUSIVE
    assert "never holds" in r.evidence["reason"] and r.evidence["min_h"] < 0
