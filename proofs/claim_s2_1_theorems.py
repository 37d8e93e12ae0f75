"""Section 2.1: the hypotheses of Theorems 1 and 3, and the smoothness of U across rho = rho0.

Theorem 1 assumes grad U_rep bounded; Theorem 3 assumes U bounded below and grad U Lipschitz;
the Hessian-based arguments assume U twice differentiable. Each is checked for the scenario's
own repellers, on U_rep's domain and on the free space the robots can actually occupy.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from itertools import pairwise

import mpmath
import numpy as np
import sympy as sp

from apfcheck.analysis.points import isolated_points
from apfcheck.analysis.radial import monotonicity_certificate, radial_profile, term_bounds
from apfcheck.claims import Corrected, RecheckResult, Verdict, Witness, claim
from apfcheck.potential import PotentialModel, exact
from apfcheck.potential.reference import reference_gradient, reference_value
from apfcheck.scenario import initial_positions


@dataclass(frozen=True)
class _Class:
    """Repellers one robot feels, with the smallest rho the free space allows (``delta``)."""

    label: str
    index: int            # index in the model built by _model_with_pair
    rho0: float
    offset: sp.Expr       # exact distance offset of the term
    delta: sp.Expr        # exact clearance; 0 when nothing keeps the robot off the pole
    multiplicity: int     # how many such terms (N - 1 for robot pairs)
    joint_factor: int     # 2 for pair terms: they act on two robots' coordinates


def _model_with_pair(scenario) -> tuple[PotentialModel, list[_Class]]:
    """The static model, plus one parked robot standing in for robot-robot repulsion."""
    pot, robots = scenario.potential, scenario.robots
    parked = []
    if pot.robots_repel and robots.count > 1:
        # Any free spot will do: a pair term depends only on the relative position.
        parked = [tuple(initial_positions(scenario)[0])]
    model = PotentialModel.from_scenario(scenario, parked=parked)
    classes = []
    surface = pot.distance == "surface"
    zero = sp.Integer(0)
    for i, rep in enumerate(model.repellers):
        if rep.kind == "tree":
            tree = scenario.trees[rep.index]
            delta = zero if surface else exact(tree.radius) + exact(robots.radius)
            classes.append(_Class(rep.label, i, rep.rho0, rep.exact_offset, delta, 1, 1))
        elif rep.kind == "fire":
            # A fire has no body and is a goal: robots must be able to reach its centre.
            classes.append(_Class(rep.label, i, rep.rho0, rep.exact_offset, zero, 1, 1))
        else:
            delta = zero if surface else 2 * exact(robots.radius)
            classes.append(_Class("robot pair", i, rep.rho0, rep.exact_offset, delta,
                                  robots.count - 1, 2))
    return model, classes


def _pole_points(model, scenario, cls: _Class, *, free: bool, n: int = 4):
    """Exact points ever closer to a pole: rho = rho0 / 4^k, k = 1..n (free space if asked)."""
    rho0 = exact(cls.rho0)
    out = []
    for k in range(1, n + 1):
        rho = rho0 / 4**k
        pts = isolated_points(model, scenario, cls.index, [rho], free=free)
        pt = next(iter(pts), None)
        if pt is None:
            return []
        out.append(pt)
    return out


def _rep_gradient_norm(model, point) -> sp.Expr:
    """Exact ||grad U_rep|| at ``point`` (goal placed at the point, so attraction is zero)."""
    g = model.gradient_at(point, goal=point)
    return sp.sqrt(sp.radsimp(g[0] ** 2 + g[1] ** 2))


def _growth_witness(model, scenario, cls: _Class, pts, parked) -> Witness:
    norms = [_rep_gradient_norm(model, p.point) for p in pts]
    p = radial_profile()
    limit = sp.limit(-p.dphi.subs({p.k_rep: model.k_rep, p.rho0: exact(cls.rho0)}), p.rho, 0,
                     "+")
    data = {
        "variables": {
            "repeller": cls.label,
            "points": [[str(c) for c in q.point] for q in pts],
            "rho": [str(q.rho) for q in pts],
            "grad_U_rep_norm": [float(v) for v in norms],
        },
        "limit_rho_to_0": str(limit),
        "note": "the goal is put at each point so that grad U = grad U_rep there",
    }

    def recheck(w: Witness) -> RecheckResult:
        values = []
        for q in w.data["variables"]["points"]:
            qf = [Fraction(c) for c in q]
            gx, gy = reference_gradient(scenario, qf, qf, parked=parked)
            values.append(mpmath.sqrt(gx**2 + gy**2))
        exact_norms = w.data["variables"]["grad_U_rep_norm"]
        agree = all(abs(v - e) <= 1e-9 * e for v, e in zip(values, exact_norms, strict=True))
        # Each step quarters rho; |phi'| ~ rho^-3 grows by about 64, so demand at least 10x.
        grows = all(b > 10 * a for a, b in pairwise(values))
        return RecheckResult(agree and grows, "mpmath numerical differentiation of eq. (1)-(2) "
                             "at 50 digits, goal at the point",
                             "norms " + ", ".join(mpmath.nstr(v, 8) for v in values))

    return Witness("state", data, recheck=recheck)


def _domains(free: Verdict, whole: Verdict, *, whole_note: str = "") -> dict:
    """The two labelled sub-results every hypothesis claim reports."""
    return {"free space": {"status": free.status.value, "message": free.message,
                           "meaning": "robot bodies outside tree bodies and each other"},
            "whole domain": {"status": whole.status.value,
                             "message": whole.message + whole_note,
                             "meaning": "every point where eq. (2) is defined, including "
                                        "inside bodies"}}


@claim(
    id="thm1.hypotheses",
    source="§2.1.1 Theorem 1",
    statement=("grad U_rep is bounded (the hypothesis of Theorem 1), for U_rep the sum of "
               "eq. (2) terms over the scenario's repellers, on the free space of the scenario "
               "(the whole domain of eq. (2) is a labelled sub-result)."),
    needs=("repulsive:khatib",),
)
def check_thm1_hypotheses(ctx):
    scenario = ctx.scenario
    model, classes = _model_with_pair(scenario)
    if not classes or model.k_rep == 0:
        return Verdict.proved("no active repeller: U_rep = 0", evidence={"classes": []})
    parked = [model.repellers[c.index].center for c in classes if c.label == "robot pair"]
    first = classes[0]
    pts = _pole_points(model, scenario, first, free=False)
    if not pts:
        return Verdict.inconclusive("no exact witness point near a pole was found",
                                    reason="witness search exhausted the rational grid")
    witness = _growth_witness(model, scenario, first, pts, parked)
    whole = Verdict.refuted(
        f"whole domain: ||grad U_rep|| = k_rep (1/rho - 1/rho0)/rho^2 grows without bound as "
        f"rho -> 0 ({first.label}: {witness.data['variables']['grad_U_rep_norm'][-1]:.3g} at "
        f"rho = {float(pts[-1].rho):.3g}); eq. (2) is unbounded on its domain", witness)
    free = _bounded_on_free_space(model, scenario, classes, parked).verdict
    evidence = {"goal_is_pole": _goal_poles(scenario),
                "monotonicity": monotonicity_certificate(),
                "domains": _domains(free, whole), **dict(free.evidence)}
    corrected = Corrected("Sub-result, whole domain of eq. (2) (points inside bodies "
                          "included): grad U_rep is bounded.", whole)
    message = f"free space: {free.message}"
    if free.witness is not None:
        return Verdict.refuted(message, free.witness, evidence=evidence, corrected=corrected)
    if free.status.value == "PROVED":
        return Verdict.proved(message, evidence=evidence, corrected=corrected)
    return Verdict.inconclusive(message, reason=free.evidence.get("reason", "see free space"),
                                evidence=evidence, corrected=corrected)


def _goal_poles(scenario) -> list[str]:
    if not scenario.potential.fires_repel:
        return []
    return [f"fire {i + 1} at {list(f.center)}: U -> +inf at the goal itself"
            for i, f in enumerate(scenario.fires)]


def _bounded_on_free_space(model, scenario, classes, parked) -> Corrected:
    statement = ("grad U_rep is bounded on the free space (robot bodies outside tree bodies and "
                 "each other), by the sum over repellers of k_rep (1/delta - 1/rho0)/delta^2 at "
                 "each repeller's clearance delta.")
    unguarded = [c for c in classes if c.delta == 0]
    if unguarded:
        cls = unguarded[0]
        pts = _pole_points(model, scenario, cls, free=True)
        if not pts:
            return Corrected(statement, Verdict.inconclusive(
                f"{cls.label} has no clearance but no free witness point was found",
                reason="witness search exhausted the rational grid"))
        return Corrected(statement, Verdict.refuted(
            f"{cls.label} has no clearance in the free space (no body keeps the robot off its "
            f"pole), so grad U_rep is unbounded where robots may go",
            _growth_witness(model, scenario, cls, pts, parked),
            evidence={"unguarded": [c.label for c in unguarded]}))
    rows, total = [], sp.Integer(0)
    for c in classes:
        b = term_bounds(k_rep=model.k_rep, rho0=exact(c.rho0), offset=c.offset,
                        delta=c.delta)
        total += c.multiplicity * b.grad_bound
        rows.append({"repeller": c.label, "delta": str(c.delta), "multiplicity": c.multiplicity,
                     "grad_bound": str(b.grad_bound), "grad_bound_float": float(b.grad_bound)})
    return Corrected(statement, Verdict.proved(
        f"certified bound ||grad U_rep|| <= {float(total):.6g} on the free space (exact "
        f"{total}), from the symbolic monotonicity of |phi'| on (0, rho0]",
        evidence={"bound": str(total), "bound_float": float(total), "terms": rows,
                  "monotonicity": monotonicity_certificate()}))


@claim(
    id="thm3.hypotheses",
    source="§2.1.3 Theorem 3",
    statement=("U is bounded below and grad U is Lipschitz continuous (the hypotheses of "
               "Theorem 3), on the free space of the scenario (the whole domain of eq. (2) is "
               "a labelled sub-result)."),
    needs=("repulsive:khatib",),
)
def check_thm3_hypotheses(ctx):
    scenario = ctx.scenario
    model, classes = _model_with_pair(scenario)
    parked = [model.repellers[c.index].center for c in classes if c.label == "robot pair"]
    if model.k_rep == 0:
        # No repeller acts (every term is identically 0): U = U_att, whose Lipschitz constant
        # is k_att; the bound below then has no repeller rows.
        classes = []
    nonneg = [_is_scaled_square_term(t) for t in model.repulsive_terms]
    evidence = {"U_bounded_below": ("U >= 0: U_att is k_att/2 times a sum of squares and every "
                                    "eq. (2) term is k_rep/2 times a square or 0"),
                "terms_are_scaled_squares": all(nonneg)}
    if not all(nonneg):
        return Verdict.inconclusive("could not confirm every term is a scaled square",
                                    reason="structural check failed", evidence=evidence)
    unguarded = [c for c in classes if c.delta == 0]
    if unguarded:
        cls = unguarded[0]
        pts = _pole_points(model, scenario, cls, free=True)
        if len(pts) < 2:
            return Verdict.inconclusive(f"{cls.label} has no clearance, but no free witness "
                                        "points were found", reason="witness search exhausted")
        witness = _lipschitz_witness(model, scenario, cls, pts, parked)
        eps = exact(cls.rho0) / 4
        corrected = _lipschitz_bound(model, scenario, classes, ctx, eps=eps)
        message = (f"free space: {cls.label} has no clearance in the free space, and the "
                   "gradient difference quotient near its pole grows without bound (up to "
                   f"{max(witness.data['variables']['difference_quotient']):.3g})")
        head = Verdict.refuted(message, witness)
        domains = _domains(head, head, whole_note=" (the free-space witness lies in the whole "
                                                   "domain too)")
        return Verdict.refuted(
            message, witness, evidence=evidence | {"goal_is_pole": _goal_poles(scenario),
                                                   "domains": domains},
            corrected=Corrected(
                f"grad U is Lipschitz on the free space minus discs of radius {float(eps):g} "
                f"around the unguarded poles ({', '.join(sorted({c.label for c in unguarded}))})",
                corrected))
    verdict = _lipschitz_bound(model, scenario, classes, ctx, eps=None)
    whole = _whole_domain_lipschitz(model, scenario, classes, parked)
    domains = _domains(verdict, whole)
    corrected = Corrected("Sub-result, whole domain of eq. (2) (points inside bodies "
                          "included): grad U is Lipschitz.", whole)
    if verdict.status.value != "PROVED":
        return Verdict.inconclusive(f"free space: {verdict.message}",
                                    reason=verdict.evidence.get("reason", "bound not proved"),
                                    evidence={**dict(verdict.evidence), "domains": domains},
                                    corrected=corrected)
    return Verdict.proved(f"free space: {verdict.message}",
                          evidence=evidence | dict(verdict.evidence) | {"domains": domains},
                          corrected=corrected)


def _whole_domain_lipschitz(model, scenario, classes, parked) -> Verdict:
    """grad U near the first repeller's pole, points inside bodies allowed."""
    if not classes or model.k_rep == 0:
        return Verdict.proved(f"whole domain: no active repeller, grad U = k_att (q - q_g) is "
                              f"Lipschitz with L = k_att = {float(model.k_att):g} everywhere")
    cls = classes[0]
    pts = _pole_points(model, scenario, cls, free=False)
    if len(pts) < 2:
        return Verdict.inconclusive("no exact points near a pole were found on the whole "
                                    "domain", reason="witness search exhausted")
    witness = _lipschitz_witness(model, scenario, cls, pts, parked)
    return Verdict.refuted(
        f"whole domain: near the pole of {cls.label} the gradient difference quotient grows "
        f"without bound (up to {max(witness.data['variables']['difference_quotient']):.3g})",
        witness)


def _is_scaled_square_term(term: sp.Expr) -> bool:
    """Whether an eq. (2) term is k_rep/2 times a square inside rho0 (0 outside), or 0."""
    if term == 0:
        return True
    if not isinstance(term, sp.Piecewise):
        return False
    inside = term.args[0][0]
    return sp.ask(sp.Q.nonnegative(inside)) is not False and _is_scaled_square(inside)


def _is_scaled_square(expr: sp.Expr) -> bool:
    coeff, rest = expr.as_coeff_Mul()
    return bool(coeff >= 0 and isinstance(rest, sp.Pow) and rest.exp == 2)


def _lipschitz_witness(model, scenario, cls, pts, parked) -> Witness:
    pairs, quotients = [], []
    for p in pts:
        a = p.point
        b = tuple(p.center[i] + (cls.offset + 2 * p.rho) * p.direction[i]
                  for i in range(2))
        ga = model.gradient_at(a, goal=(0, 0))
        gb = model.gradient_at(b, goal=(0, 0))
        num = sp.sqrt(sp.radsimp((ga[0] - gb[0]) ** 2 + (ga[1] - gb[1]) ** 2))
        den = sp.sqrt(sp.radsimp((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2))
        pairs.append([[str(v) for v in a], [str(v) for v in b]])
        quotients.append(float(num / den))
    data = {"variables": {"repeller": cls.label, "pairs": pairs,
                          "difference_quotient": quotients},
            "note": "||grad U(a) - grad U(b)|| / ||a - b|| for a at rho and b at 2 rho, goal 0"}

    def recheck(w: Witness) -> RecheckResult:
        values = []
        for a, b in w.data["variables"]["pairs"]:
            af, bf = [Fraction(v) for v in a], [Fraction(v) for v in b]
            ga = reference_gradient(scenario, af, (0, 0), parked=parked)
            gb = reference_gradient(scenario, bf, (0, 0), parked=parked)
            d = mpmath.sqrt(sum((mpmath.mpf(x.numerator) / x.denominator
                                 - mpmath.mpf(y.numerator) / y.denominator) ** 2
                                for x, y in zip(af, bf, strict=True)))
            values.append(mpmath.sqrt((ga[0] - gb[0]) ** 2 + (ga[1] - gb[1]) ** 2) / d)
        agree = all(abs(v - e) <= 1e-9 * e for v, e in
                    zip(values, w.data["variables"]["difference_quotient"], strict=True))
        grows = all(b > 10 * a for a, b in pairwise(values))
        return RecheckResult(agree and grows, "mpmath numerical differentiation of eq. (1)-(2) "
                             "at 50 digits", "quotients " +
                             ", ".join(mpmath.nstr(v, 8) for v in values))

    return Witness("state", data, recheck=recheck)


def _lipschitz_bound(model, scenario, classes, ctx, *, eps) -> Verdict:
    rows, total_static, total_pairs = [], sp.Integer(0), sp.Integer(0)
    for c in classes:
        delta = c.delta if c.delta > 0 else eps
        b = term_bounds(k_rep=model.k_rep, rho0=exact(c.rho0), offset=c.offset, delta=delta)
        contribution = c.multiplicity * c.joint_factor * b.lipschitz
        if c.label == "robot pair":
            total_pairs += contribution
        else:
            total_static += contribution
        rows.append({"repeller": c.label, "delta": float(delta), "lipschitz": float(b.lipschitz),
                     "lipschitz_exact": b.lipschitz,
                     "hessian_bound": float(b.hessian_bound), "count": c.multiplicity,
                     "joint_factor": c.joint_factor})
    total = model.k_att + total_static + total_pairs
    static = model.k_att + total_static
    # The sampled model holds one parked robot: one pair term acting on one robot.
    single = static + sum((r["lipschitz_exact"] for r in rows if r["repeller"] == "robot pair"),
                          sp.Integer(0))
    # Sanity check of the certified constant on random pairs in the free space.
    observed = _sampled_quotient(model, scenario, classes, ctx, eps=eps)
    evidence = {"lipschitz_bound": str(total), "lipschitz_float": float(total),
                "single_robot_static_bound": float(static),
                "single_robot_with_one_neighbour_bound": float(single), "terms": rows,
                "sampled_max_quotient": observed,
                "derivation": ("Hessian eigenvalues phi'' and phi'/r bounded at rho = delta/2; "
                               "segments entering rho < delta/2 are long enough that "
                               "2 |phi'(delta)| / chord bounds them (apfcheck.analysis.radial)"),
                "monotonicity": monotonicity_certificate()}
    if observed["max"] > float(single) * (1 + 1e-9):
        return Verdict.inconclusive("a sampled difference quotient exceeded the certified bound",
                                    reason="bound derivation inconsistent", evidence=evidence)
    region = "the free space" if eps is None else f"the free space minus {float(eps):g}-discs"
    return Verdict.proved(
        f"certified: grad U is Lipschitz on {region} with L <= {float(total):.6g} in joint "
        f"coordinates ({float(static):.6g} for one robot among static repellers); sampled "
        f"quotients reach {observed['max']:.4g}", evidence=evidence)


def _sampled_quotient(model, scenario, classes, ctx, *, eps) -> dict:
    rng = ctx.rng()
    n = ctx.settings.search_samples
    xmin, xmax, ymin, ymax = scenario.arena.bounds
    static = classes
    pts = rng.uniform([xmin, ymin], [xmax, ymax], size=(4 * n, 2))
    keep = np.ones(len(pts), dtype=bool)
    for c in static:
        rep = model.repellers[c.index]
        rho = np.hypot(*(pts - np.array(rep.center)).T) - rep.offset
        keep &= rho >= float(c.delta if c.delta > 0 else eps)
    pts = pts[keep]
    if len(pts) < 2:
        return {"pairs": 0, "max": 0.0}
    half = len(pts) // 2
    a = pts[:half]
    # Near pairs probe the Hessian, random pairs the segments that cross excluded discs.
    b = np.concatenate([a[: half // 2] + rng.normal(scale=1e-3, size=(half // 2, 2)),
                        pts[half: half + (half - half // 2)]])
    ok = np.ones(len(b), dtype=bool)
    for c in static:
        rep = model.repellers[c.index]
        rho = np.hypot(*(b - np.array(rep.center)).T) - rep.offset
        ok &= rho >= float(c.delta if c.delta > 0 else eps)
    a, b = a[: len(b)][ok], b[ok]
    f = model.numpy
    goal = np.zeros(2)
    q = np.linalg.norm(f.gradient(a, goal) - f.gradient(b, goal), axis=1) / np.linalg.norm(
        a - b, axis=1)
    return {"pairs": len(a), "max": float(np.max(q)) if len(q) else 0.0}


def _one_sided_rows(model, classes) -> list[dict]:
    p = radial_profile()
    rows = []
    for rho0 in sorted({c.rho0 for c in classes}):
        subs = {p.k_rep: model.k_rep, p.rho0: exact(rho0)}
        at = {name: sp.radsimp(e.subs(subs).subs(p.rho, exact(rho0)))
              for name, e in (("phi", p.phi), ("dphi", p.dphi), ("d2phi", p.d2phi))}
        rows.append({"rho0": rho0, "inside": {k: str(v) for k, v in at.items()},
                     "outside": {"phi": "0", "dphi": "0", "d2phi": "0"}})
    return rows


@claim(
    id="model.regularity",
    source="§2.1.3, §2.5 (Lyapunov and LaSalle theorems: 'a continuously differentiable "
           "function V'); eq. (2)",
    statement=("U is continuously differentiable on the free space, including across the "
               "switching circles rho = rho0, as the Lyapunov and LaSalle steps need."),
    needs=("repulsive:khatib",),
)
def check_regularity(ctx):
    model, classes = _model_with_pair(ctx.scenario)
    if not classes or model.k_rep == 0:
        return Verdict.proved("no repeller: U is a quadratic, hence C-infinity",
                              evidence={"classes": []})
    rows = _one_sided_rows(model, classes)
    c1 = all(r["inside"]["phi"] == "0" and r["inside"]["dphi"] == "0" for r in rows)
    evidence = {"one_sided_values": rows,
                "note": "C^2 is not what the paper states; see the finding model.hessian-jump"}
    if c1:
        return Verdict.proved("exact one-sided values at every influence radius rho0: phi = "
                              "phi' = 0 on both sides, so U and grad U are continuous across "
                              "every switching circle (and smooth off them)", evidence=evidence)
    bad = next(r for r in rows if r["inside"]["phi"] != "0" or r["inside"]["dphi"] != "0")
    return Verdict.inconclusive(f"U or grad U does not vanish at rho0 = {bad['rho0']:g}",
                                reason="unexpected radial profile", evidence=evidence)


@claim(
    id="model.hessian-jump",
    source="apfcheck finding (the paper does not state C^2); eq. (2)",
    statement=("apfcheck finding: U is not C^2: its second radial derivative jumps by "
               "k_rep / rho0^4 across every switching circle rho = rho0, so the Hessian is "
               "discontinuous there (U is C^{1,1} where the robot keeps a clearance)."),
    needs=("repulsive:khatib",),
    kind="finding",
)
def check_hessian_jump(ctx):
    scenario = ctx.scenario
    model, classes = _model_with_pair(scenario)
    if not classes or model.k_rep == 0:
        return Verdict.inconclusive("no repeller, so no switching circle",
                                    reason="the finding has no subject in this scenario")
    rows = _one_sided_rows(model, classes)
    jump = rows[0]
    cls = next(c for c in classes if c.rho0 == jump["rho0"])
    pt = next(iter(isolated_points(model, scenario, cls.index, [exact(cls.rho0)])), None)
    if pt is None:
        return Verdict.inconclusive("no ray from a repeller reaches rho0 clear of the others",
                                    reason="witness search exhausted")
    parked = [model.repellers[c.index].center for c in classes if c.label == "robot pair"]
    # Repellers at the same centre with the same offset and rho0 (two trees planted on one
    # spot) switch on the very same circle: their jumps add up along the ray.
    rep = model.repellers[cls.index]
    m = len([k for k in pt.active if model.repellers[k].rho0 == rep.rho0
             and model.repellers[k].exact_offset == rep.exact_offset])
    d2 = m * sp.Rational(jump["inside"]["d2phi"])
    inside, outside = _mp_second_derivatives(scenario, pt.point, pt.direction, parked)
    agree = abs(inside - float(d2)) < 1e-6 * float(d2) and abs(outside) < 1e-6 * float(d2)
    evidence = {"one_sided_values": rows, "repeller": cls.label,
                "coincident_switching_terms": m,
                "ray_point_at_rho0": [str(v) for v in pt.point],
                "mpmath_second_derivative_inside": float(inside),
                "mpmath_second_derivative_outside": float(outside)}
    if d2 != 0 and agree:
        return Verdict.proved(
            f"exact one-sided values: d^2 U/d rho^2 = {m if m > 1 else ''}"
            f"{' x ' if m > 1 else ''}k_rep/rho0^4 = {float(d2):g} inside "
            f"rho0 = {jump['rho0']:g}, 0 outside; an mpmath second derivative of eq. (1)-(2) "
            f"along a ray from {cls.label} gives {float(inside):.6g} and {float(outside):.2g}",
            evidence=evidence)
    return Verdict.inconclusive("the exact jump and the mpmath derivatives disagree",
                                reason=f"exact {d2}, mpmath {inside} / {outside}",
                                evidence=evidence)


def _mp_second_derivatives(scenario, point, direction, parked):
    """Second derivative of U along the ray, by mpmath, just inside and just outside rho0
    (the attraction's constant curvature removed)."""
    c = [Fraction(str(v)) for v in point]
    u = [Fraction(str(v)) for v in direction]
    h = mpmath.mpf("1e-12")

    def q(t):
        return [mpmath.mpf(c[i].numerator) / c[i].denominator
                + t * mpmath.mpf(u[i].numerator) / u[i].denominator for i in range(2)]

    def along(t):
        return reference_value(scenario, q(t), (0, 0), parked=parked)

    def attraction(t):
        return mpmath.mpf(repr(scenario.potential.k_att)) / 2 * sum(v ** 2 for v in q(t))

    with mpmath.workdps(60):
        inside = mpmath.diff(along, -h, 2) - mpmath.diff(attraction, -h, 2)
        outside = mpmath.diff(along, h, 2) - mpmath.diff(attraction, h, 2)
    return inside, outside
