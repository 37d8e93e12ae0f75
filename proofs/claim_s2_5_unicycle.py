"""Section 2.5.1: the Lyapunov decrease claimed along the unicycle dynamics (17) with (23)."""

from __future__ import annotations

import functools
from fractions import Fraction

import mpmath
import sympy as sp

from apfcheck.analysis.points import isolated_points
from apfcheck.claims import RecheckResult, Verdict, Witness, claim
from apfcheck.potential import PotentialModel, exact
from apfcheck.potential.reference import reference_gradient


def _search(model, scenario, *, want: str):
    """First exact (point, goal) near one tree where the requested inequality fails.

    ``want="bound"``: heading aligned with F = -grad U, yet -||F||^2 > -k_att ||q - q_g||^2.
    ``want="sign"``:  heading aligned, yet grad U_rep . q_dot < 0.
    The goal is placed on the line through the tree centre and the point: behind the tree for
    ``bound`` (repulsion opposes attraction), beyond the point for ``sign`` (the robot leaves
    the influence zone toward its goal).
    """
    k_att = model.k_att
    for index, rep in enumerate(model.repellers):
        if rep.kind != "tree":
            continue
        rho0 = exact(rep.rho0)
        for pt in isolated_points(model, scenario, index,
                                  [rho0 * sp.Rational(k, 40) for k in (39, 38, 36, 34, 30)]):
            for t in (sp.Rational(k, 10) for k in (5, 4, 3, 6, 2, 7, 8)):
                sign = -1 if want == "bound" else 1
                dist = (pt.rho + rep.exact_offset + t) if want == "sign" else t
                goal = tuple(pt.center[i] + sign * dist * pt.direction[i] for i in range(2))
                if not scenario.arena.contains((float(goal[0]), float(goal[1]))):
                    continue
                grad = model.gradient_at(pt.point, goal=goal)
                att = [k_att * (pt.point[i] - goal[i]) for i in range(2)]
                rep_grad = [grad[i] - att[i] for i in range(2)]
                force = [-grad[i] for i in range(2)]
                f2 = sum(v**2 for v in force)
                if want == "bound":
                    bound = -k_att * sum((pt.point[i] - goal[i]) ** 2 for i in range(2))
                    if -f2 > bound:
                        return pt, goal, force, rep_grad, -f2, bound
                else:
                    dot = sum(rep_grad[i] * force[i] for i in range(2))
                    if dot < 0:
                        return pt, goal, force, rep_grad, dot, None
    return None


def _mp(s: str) -> mpmath.mpf:
    f = Fraction(s)
    return mpmath.mpf(f.numerator) / f.denominator


@claim(
    id="unicycle.lyapunov-decrease",
    source="§2.5.1, dynamics (17), controls (23)",
    statement=("Along the unicycle dynamics (17) with v_i = ||F|| and heading arctan2(F_y, F_x) "
               "(23), dV_i/dt <= -k_att ||q_i - q_g||^2, because the repulsive potentials "
               "satisfy grad U_rep . q_dot >= 0 by design."),
    needs=("trees", "attractive:quadratic", "repulsive:khatib"),
)
def check_unicycle(ctx):
    scenario = ctx.scenario
    model = PotentialModel.from_scenario(scenario)
    found_bound = _search(model, scenario, want="bound")
    found_sign = _search(model, scenario, want="sign")
    if found_bound is None or found_sign is None:
        return Verdict.not_refuted(
            "no exact counterexample on the rational search grid near the trees",
            budget={"grid": "5 distances x 36 directions x 7 goal offsets per tree"})
    pt, goal, force, _, vdot, bound = found_bound
    pt2, goal2, _, _, dot, _ = found_sign
    f_norm = sp.sqrt(sum(v**2 for v in force))
    theta = float(sp.atan2(force[1], force[0]))
    variables = {
        "bound_case": {
            "x": str(pt.point[0]), "y": str(pt.point[1]), "theta": theta,
            "theta_is": "arctan2(F_y, F_x): the heading (23) asks for",
            "goal": [str(goal[0]), str(goal[1])], "v": float(f_norm),
            "V_dot": str(vdot), "V_dot_float": float(vdot),
            "claimed_bound": str(bound), "claimed_bound_float": float(bound)},
        "reversed_heading_case": {
            "x": str(pt.point[0]), "y": str(pt.point[1]), "theta": theta + float(sp.pi),
            "goal": [str(goal[0]), str(goal[1])], "V_dot": str(-vdot),
            "V_dot_float": float(-vdot),
            "note": "while the robot still turns toward (23)'s heading, V grows"},
        "sign_case": {
            "x": str(pt2.point[0]), "y": str(pt2.point[1]),
            "goal": [str(goal2[0]), str(goal2[1])],
            "grad_U_rep_dot_q_dot": str(dot), "grad_U_rep_dot_q_dot_float": float(dot)},
    }

    def recheck(w: Witness) -> RecheckResult:
        v = w.data["variables"]
        k_att = mpmath.mpf(repr(scenario.potential.k_att))
        out = []
        b = v["bound_case"]
        q, g = (b["x"], b["y"]), b["goal"]
        gu = reference_gradient(scenario, [Fraction(c) for c in q], [Fraction(c) for c in g])
        f = (-gu[0], -gu[1])
        speed = mpmath.sqrt(f[0] ** 2 + f[1] ** 2)
        th = mpmath.atan2(f[1], f[0])
        vdot_aligned = gu[0] * speed * mpmath.cos(th) + gu[1] * speed * mpmath.sin(th)
        vdot_reversed = gu[0] * speed * mpmath.cos(th + mpmath.pi) + gu[1] * speed * mpmath.sin(
            th + mpmath.pi)
        claimed = -k_att * sum((_mp(q[i]) - _mp(g[i])) ** 2 for i in range(2))
        out.append(vdot_aligned > claimed)
        out.append(vdot_reversed > 0)
        s = v["sign_case"]
        q2, g2 = (s["x"], s["y"]), s["goal"]
        gu2 = reference_gradient(scenario, [Fraction(c) for c in q2], [Fraction(c) for c in g2])
        rep = [gu2[i] - k_att * (_mp(q2[i]) - _mp(g2[i])) for i in range(2)]
        qdot = (-gu2[0], -gu2[1])
        out.append(rep[0] * qdot[0] + rep[1] * qdot[1] < 0)
        return RecheckResult(all(out), "mpmath: grad U by numerical differentiation of eq. (1)-"
                             "(2), dynamics (17) with v = ||F|| and theta from arctan2",
                             f"aligned V_dot = {mpmath.nstr(vdot_aligned, 8)} > bound "
                             f"{mpmath.nstr(claimed, 8)}; reversed V_dot = "
                             f"{mpmath.nstr(vdot_reversed, 8)}; grad U_rep . q_dot = "
                             f"{mpmath.nstr(rep[0] * qdot[0] + rep[1] * qdot[1], 8)}")

    witness = Witness("state", {"variables": variables}, recheck=recheck)
    evidence = {
        "derivation": ("V_dot = grad V . q_dot = -||F||^2 cos(theta - theta_des) along (17) with "
                       "v = ||F||; the paper's expression replaces k_att (q - q_g) . q_dot by "
                       "-k_att ||q - q_g||^2 and flips the sign of the repulsive term"),
        "robot_robot_terms": ("V_i also contains U_rep,ij of moving robots j, whose motion adds "
                              "-grad_j U_rep,ij . q_dot_j terms the paper omits"),
        "filter_note": ("with a barrier certificate in the loop (paper-code), u differs from "
                        "-grad U and the corrected bound needs the filter's own analysis"),
    }
    # No corrected statement: the Robotarium mapping drives its projection point at p_dot = u by
    # construction (it is that mapping's definition), so "dV/dt = -||grad U(p)||^2 along it"
    # holds for every scenario and says nothing about this one.  The identity stays on record.
    evidence["robotarium_projection_identity"] = _projection_note()
    evidence["corrected_omitted"] = ("what holds instead, dV/dt = -||grad U(p)||^2 for the "
                                     "Robotarium's projection point, is p_dot = u by that "
                                     "mapping's definition, for every scenario")
    return Verdict.refuted(
        f"at q = ({float(pt.point[0]):.4g}, {float(pt.point[1]):.4g}), heading aligned with F, "
        f"dV/dt = {float(vdot):.4g} > -k_att||q - q_g||^2 = {float(bound):.4g}; reversing the "
        f"heading gives dV/dt = {float(-vdot):.4g} > 0; and at q = ({float(pt2.point[0]):.4g}, "
        f"{float(pt2.point[1]):.4g}) grad U_rep . q_dot = {float(dot):.4g} < 0",
        witness, evidence=evidence)


@functools.cache
def _projection_note() -> dict:
    """The Robotarium mapping's own identity, kept as a note (it is no finding): driving the
    point p = q + l (cos theta, sin theta) with v = cos theta u_x + sin theta u_y and
    omega = (-sin theta u_x + cos theta u_y)/l gives p_dot = u, and with omega scaled by
    lambda in [0, 1], dV/dt = -(u.e)^2 - lambda (u.e_perp)^2 for u = -grad U(p)."""
    th, l_, ux, uy, lam = sp.symbols("theta l u_x u_y lambda", real=True)
    v = sp.cos(th) * ux + sp.sin(th) * uy
    w = (-sp.sin(th) * ux + sp.cos(th) * uy) / l_
    # p = (x + l cos th, y + l sin th): p_dot = v (cos, sin) + l w (-sin, cos).
    pdot = sp.Matrix([v * sp.cos(th) - l_ * w * sp.sin(th), v * sp.sin(th) + l_ * w * sp.cos(th)])
    identity = (pdot - sp.Matrix([ux, uy])).applyfunc(sp.trigsimp)
    # Clipping omega to lambda * omega (0 <= lambda <= 1): V_dot = grad U . p_dot with u = -grad U.
    pdot_c = sp.Matrix([v * sp.cos(th) - l_ * lam * w * sp.sin(th),
                        v * sp.sin(th) + l_ * lam * w * sp.cos(th)])
    vdot_c = sp.expand(-(ux * pdot_c[0] + uy * pdot_c[1]))
    a = sp.cos(th) * ux + sp.sin(th) * uy
    b = -sp.sin(th) * ux + sp.cos(th) * uy
    clipped = sp.trigsimp(sp.expand(vdot_c + a**2 + lam * b**2))
    return {"note": ("the definition of the Robotarium's si_to_uni mapping, true for every "
                     "scenario: it is why paper-code's projection point follows -grad U, not a "
                     "corrected form of this claim"),
            "p_dot_minus_u": [str(e) for e in identity],
            "clipped_V_dot": "-(u . e)^2 - lambda (u . e_perp)^2", "residual": str(clipped),
            "reduced": bool(all(e == 0 for e in identity) and clipped == 0)}
