"""Section 2.3: the equilibrium balance of eq. (25) against grad U = 0."""

from __future__ import annotations

from fractions import Fraction

import mpmath
import sympy as sp

from apfcheck.analysis.identities import repulsive_force_identity
from apfcheck.analysis.points import isolated_points
from apfcheck.claims import Corrected, RecheckResult, Verdict, Witness, claim
from apfcheck.potential import PotentialModel, exact
from apfcheck.potential.reference import reference_gradient


def _fr(v) -> Fraction:
    v = sp.Rational(v)
    return Fraction(int(v.p), int(v.q))


def _eq25_rhs(k_rep, rho0, rho, diff):
    """Eq. (25)'s right-hand side for one repeller, as written: no 1/rho on (x_i - x_j)."""
    return k_rep * (1 / rho - 1 / rho0) / rho**2 * diff


@claim(
    id="eq25.equilibrium-balance",
    source="§2.3 eq. (24)-(25)",
    statement=("At equilibrium (F_x = F_y = 0), k_att (x_i - x_g) = sum_j k_rep (1/rho_ij - "
               "1/rho0) rho_ij^-2 (x_i - x_j), and likewise in y: the balance is equivalent to "
               "grad U = 0 with eq. (7)'s force."),
    needs=("attractive:quadratic", "repulsive:khatib"),
)
def check_eq25(ctx):
    scenario = ctx.scenario
    model = PotentialModel.from_scenario(scenario)
    if not model.repellers:
        return Verdict.proved("no repellers: both sides reduce to k_att (q - q_g) = 0",
                              evidence={"repellers": 0})
    k_att, k_rep = model.k_att, model.k_rep
    # Search exact points at rational distance from one repeller, clear of all others, and pick
    # the goal that makes eq. (25) hold there exactly; then grad U must vanish if (25) is right.
    candidate = None
    for index, rep in enumerate(model.repellers):
        rho0 = exact(rep.rho0)
        rhos = [rho0 * sp.Rational(k, 20) for k in (19, 17, 15, 13, 11)]
        for pt in isolated_points(model, scenario, index, rhos):
            rhs = [sum(_eq25_rhs(k_rep, exact(model.repellers[a].rho0), pt.rho,
                                 pt.point[i] - pt.center[i]) for a in pt.active)
                   for i in range(2)]
            goal = tuple(pt.point[i] - rhs[i] / k_att for i in range(2))
            in_arena = scenario.arena.contains((float(goal[0]), float(goal[1])))
            candidate = (pt, goal, rhs)
            if in_arena:
                break
        if candidate and scenario.arena.contains(tuple(float(g) for g in candidate[1])):
            break
    if candidate is None:
        return Verdict.inconclusive("no exact witness point clear of other repellers was found",
                                    reason="witness search exhausted the rational grid")
    pt, goal, rhs = candidate
    grad = model.gradient_at(pt.point, goal=goal)
    lhs = [k_att * (pt.point[i] - goal[i]) for i in range(2)]
    variables = {
        "point": [str(v) for v in pt.point], "point_float": [float(v) for v in pt.point],
        "goal": [str(v) for v in goal], "goal_float": [float(v) for v in goal],
        "repeller": model.repellers[pt.active[0]].label,
        "active_terms": [model.repellers[a].label for a in pt.active],
        "rho": str(pt.rho),
        "eq25_lhs": [str(v) for v in lhs], "eq25_rhs": [str(v) for v in rhs],
        "grad_U": [str(v) for v in grad], "grad_U_float": [float(v) for v in grad],
    }
    offsets = sorted({r.exact_offset for r in model.repellers})
    identities = {off: repulsive_force_identity("drho", offset=off) for off in offsets}
    evidence = {
        "reading": ("eq. (25) is read charitably, summing only repellers within rho0; read "
                    "literally over all j, repellers beyond rho0 would add terms with "
                    "1/rho - 1/rho0 < 0, a second defect"),
        "dimension": ("eq. (25)'s right-hand side has units 1/length^2 where -grad U_rep has "
                      "1/length^3: the unit vector (q_i - q_j)/rho_ij of eq. (7) lost its 1/rho"),
    }
    if all(g == 0 for g in grad):
        return Verdict.inconclusive("the witness point happened to be a true equilibrium",
                                    reason="degenerate witness", evidence=evidence)

    def recheck(w: Witness) -> RecheckResult:
        v = w.data["variables"]
        p = [Fraction(s) for s in v["point"]]
        g = [Fraction(s) for s in v["goal"]]
        rep = model.repellers[pt.active[0]]
        c = [_fr(exact(rep.center[0])), _fr(exact(rep.center[1]))]
        rho = Fraction(v["rho"])
        k_a, k_r = _fr(k_att), _fr(k_rep)
        rhs_f = [sum(k_r * (1 / rho - 1 / _fr(exact(model.repellers[a].rho0))) / rho**2
                     * (p[i] - c[i]) for a in pt.active) for i in range(2)]
        balance_holds = all(k_a * (p[i] - g[i]) == rhs_f[i] for i in range(2))
        ref = reference_gradient(scenario, p, g)
        norm = mpmath.sqrt(ref[0] ** 2 + ref[1] ** 2)
        ok = balance_holds and norm > 1e-6
        return RecheckResult(ok, "eq. (25) in exact fractions; grad U by mpmath numerical "
                             "differentiation of eq. (1)-(2) at 50 digits",
                             f"eq. (25) holds exactly: {balance_holds}; |grad U| = "
                             f"{mpmath.nstr(norm, 10)}")

    witness = Witness("state", {"variables": variables}, recheck=recheck)
    # The corrected balance, put to work on this scenario: at the witness point it names the
    # goal for which q is an equilibrium, and grad U must vanish there exactly.
    rhs_c = [sum(_eq25_rhs(k_rep, exact(model.repellers[a].rho0), pt.rho,
                           pt.point[i] - pt.center[i]) / pt.rho for a in pt.active)
             for i in range(2)]
    goal_c = tuple(sp.nsimplify(pt.point[i] - rhs_c[i] / k_att) for i in range(2))
    grad_c = [sp.simplify(g) for g in model.gradient_at(pt.point, goal=goal_c)]
    corrected_ok = all(i.holds for i in identities.values()) and all(g == 0 for g in grad_c)
    active = ", ".join(model.repellers[a].label for a in pt.active)
    corrected = Corrected(
        "grad U = 0 if and only if k_att (q_i - q_g) = sum over repellers with rho_j <= rho0 of "
        "k_rep (1/rho_j - 1/rho0) rho_j^-2 (q_i - q_j)/||q_i - q_j|| (eq. 7's unit vector "
        f"kept). At this scenario's witness point q = ({float(pt.point[0]):.4g}, "
        f"{float(pt.point[1]):.4g}) ({active} active) the corrected balance puts the goal at "
        f"({float(goal_c[0]):.4g}, {float(goal_c[1]):.4g}), where q is an equilibrium, not at "
        f"eq. (25)'s ({float(goal[0]):.4g}, {float(goal[1]):.4g}).",
        Verdict.proved("symbolic identity: the corrected balance minus grad U reduces to 0 per "
                       "term and branch, for every distance offset of this scenario; and grad U "
                       "at the witness point with the corrected goal is exactly (0, 0)",
                       evidence={"per_offset_difference": {
                           f"offset={off}": [str(d) for d in i.inner_difference]
                           for off, i in identities.items()},
                           "corrected_goal": [str(v) for v in goal_c],
                           "grad_U_at_corrected_goal": [str(v) for v in grad_c]})
        if corrected_ok else
        Verdict.inconclusive("the corrected balance did not reduce to an identity, or grad U "
                             "does not vanish at the goal it names",
                             reason="symbolic reduction incomplete",
                             evidence={"grad_U_at_corrected_goal": [str(v) for v in grad_c]}))
    return Verdict.refuted(
        f"at q = ({float(pt.point[0]):.4g}, {float(pt.point[1]):.4g}) with goal "
        f"({float(goal[0]):.4g}, {float(goal[1]):.4g}) eq. (25) holds exactly, yet grad U = "
        f"({float(grad[0]):.4g}, {float(grad[1]):.4g}) != 0: eq. (25) drops a factor 1/rho",
        witness, evidence=evidence, corrected=corrected)
