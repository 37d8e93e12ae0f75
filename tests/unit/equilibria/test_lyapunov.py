"""Lyapunov candidates: certified decrease, exact refutation, sublevel sets, the claim."""

import sys
from dataclasses import replace
from pathlib import Path

import sympy as sp

from apfcheck.claims import ClaimContext
from apfcheck.equilibria.lyapunov import LyapunovModel, check_lyapunov
from apfcheck.potential._examples import family_scenario
from apfcheck.scenario.model import Lyapunov
from apfcheck.settings import get_profile

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "proofs"))
from claim_lyapunov import check_lyapunov_decrease

NEAR_DOCK = (0.6, 1.0, -1.0, -0.6)


def with_candidate(expression, *, family="khatib", dynamics="single-integrator",
                   region=NEAR_DOCK):
    return replace(family_scenario(family),
                   lyapunov=(Lyapunov("V", expression, dynamics, region),))


def test_dvdt_of_the_potential_is_minus_the_squared_gradient():
    lm = LyapunovModel.from_scenario(with_candidate("U"), 0)
    pt = {lm.states[0]: sp.Rational(1, 5), lm.states[1]: sp.Rational(-1, 3)}
    grad = [g.subs(dict(zip(lm.potential.symbols, [*pt.values(), sp.Rational(9, 10),
                                                    sp.Rational(-9, 10)], strict=True)))
            for g in lm.potential.gradient]
    assert sp.simplify(lm.dvdt.subs(pt) + grad[0] ** 2 + grad[1] ** 2) == 0


def test_potential_is_certified_near_the_dock_with_a_sublevel_set():
    for family in ("khatib", "ge-cui"):
        r = check_lyapunov(with_candidate("U", family=family), 0, max_boxes=5000)
        assert r.status == "certified", r
        # The dock is 0.1 from the arena edge and U = k_att/2 d^2 there: c = 0.005.
        assert r.sublevel is not None and abs(r.sublevel - 0.005) < 1e-9
        assert r.V_goal < r.sublevel


def test_distance_squared_is_refuted_with_an_exact_state():
    r = check_lyapunov(with_candidate("(x - gx)^2 + (y - gy)^2", region=None), 0,
                       max_boxes=5000)
    assert r.status == "refuted"
    lm = LyapunovModel.from_scenario(with_candidate("(x - gx)^2 + (y - gy)^2", region=None), 0)
    state = [sp.Rational(v) for v in r.witness["state_exact"]]
    assert lm.dvdt.subs(dict(zip(lm.states, state, strict=True))) > 0


def test_claim_refutation_is_rechecked_independently():
    s = with_candidate("(x - gx)^2 + (y - gy)^2", region=None)
    v = check_lyapunov_decrease(ClaimContext(scenario=s, settings=get_profile("quick"),
                                             scenarios={}))
    assert v.status == "REFUTED"
    assert v.witness.recheck(v.witness).ok


def test_unicycle_candidate_gets_an_honest_status():
    r = check_lyapunov(with_candidate("U", dynamics="unicycle"), 0, max_boxes=3000)
    assert r.status in ("certified", "undecided")
    assert r.status != "certified" or r.sublevel is not None


def test_a_kinked_candidate_is_certified_through_its_heaviside_terms():
    # SymPy's dV/dt of max holds Heaviside terms, which used to have no interval form
    # ("undecided"); they are enclosed now (the hull [0, 1] across a switch).
    lm = LyapunovModel.from_scenario(with_candidate("max(U, U/2)"), 0)
    assert lm.dvdt.has(sp.Heaviside)
    r = check_lyapunov(with_candidate("max(U, U/2)"), 0, max_boxes=5000)
    assert r.status == "certified", r


def test_the_claim_reads_its_box_budget_from_the_settings_and_names_it():
    # The same candidate is certified with the quick budget (8,000 boxes) and stops after
    # 10 with a smaller Settings.lyapunov_max_boxes, which the INCONCLUSIVE reason names.
    s = with_candidate("U")
    quick = get_profile("quick")
    assert quick.lyapunov_max_boxes == 8_000
    assert check_lyapunov_decrease(ClaimContext(scenario=s, settings=quick,
                                                scenarios={})).status == "PROVED"
    v = check_lyapunov_decrease(ClaimContext(
        scenario=s, settings=quick.replace(lyapunov_max_boxes=10), scenarios={}))
    assert v.status == "INCONCLUSIVE"
    assert v.evidence["V"]["stats"]["max_boxes"] == 10
    assert "box budget lyapunov_max_boxes=10 exhausted for V" in v.evidence["reason"]
