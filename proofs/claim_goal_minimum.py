"""Every goal is a strict local minimum of the robot's potential, for any potential family.

A goal that is itself a repeller's pole (a fire that repels, in ``paper-code``) is no minimum:
U is +infinity there and no robot reaches it.  Such a goal refutes the claim; the corrected
statement gives what the field has instead, the certified ring of minima around the pole, and
where it lies against the goal's extinguishing radius.
"""

from __future__ import annotations

import math
from fractions import Fraction

import mpmath
import sympy as sp

from apfcheck.claims import Corrected, RecheckResult, Verdict, Witness, claim
from apfcheck.equilibria._codac import interval_rounding
from apfcheck.equilibria.certify import Krawczyk, classify_zero, interval_model, krawczyk
from apfcheck.potential import PotentialModel, exact
from apfcheck.potential.reference import reference_gradient, reference_hessian, reference_value


def _goals(scenario):
    out = [("dock", tuple(scenario.dock.center), scenario.dock.radius)]
    out += [(f"fire {k + 1}", tuple(f.center), f.radius) for k, f in enumerate(scenario.fires)]
    return out


def _ring(scenario, goal) -> dict | None:
    """The certified ring of minima of U around the pole at ``goal``, or None.

    Out to the reach of the next repeller U depends on the distance r to the goal only, so
    its critical points there are the circles U'(r) = 0; each root is isolated by a 1-D
    Krawczyk test (the certified enumeration's own), and U'' > 0 on its enclosure makes the
    circle one of (non-strict) local minima.  Returns the smallest such circle outside the
    pole's proved zero-free hole, with its enclosure, or None when none is certified."""
    from apfcheck.equilibria.certify import prove_hole, radial_functions, ring_roots

    im = interval_model(scenario)
    xmin, xmax, ymin, ymax = scenario.arena.bounds
    with interval_rounding():
        for k, g in enumerate(im.groups):
            if tuple(g.center) != tuple(goal) or g.offset > 0:
                continue
            hole = prove_hole(im, k, goal)
            if hole is None:
                return None
            reach = min((math.dist(g.center, o.center) - o.offset - max(o.rho0)
                         for j, o in enumerate(im.groups) if j != k), default=math.inf)
            r_out = min(reach, math.hypot(xmax - xmin, ymax - ymin)) * (1 - 1e-9)
            if r_out <= hole:
                return None
            f1, f2 = radial_functions(im, k)
            roots, undecided = ring_roots(f1, f2, hole, r_out)
            minima = sorted((lo, hi) for lo, hi, kind in roots if kind == "minimum")
            if not minima:
                return None
            lo, hi = minima[0]
            return {"radius": (lo + hi) / 2, "radius_enclosure": [lo, hi],
                    "radial_region": [hole, r_out], "other_radial_roots": len(roots) - 1,
                    "undecided_intervals": len(undecided),
                    "method": "1-D Krawczyk on U'(r) with U''(r) > 0 on the enclosure (codac), "
                              "U radial out to the next repeller's reach"}
    return None


def _recheck_pole(w: Witness, scenario) -> RecheckResult:
    """mpmath reference potential: U = +inf at the goal, finite a little away from it."""
    v = w.data["variables"]
    g = [Fraction(c) for c in v["goal_exact"]]
    at = reference_value(scenario, g, g)
    near = [reference_value(scenario, (g[0] + Fraction(r), g[1]), g) for r in ("1e-3", "1e-2")]
    ok = at == mpmath.inf and all(mpmath.isfinite(u) for u in near) and near[0] > near[1]
    return RecheckResult(bool(ok), "mpmath reference potential of eq. (1)-(2) (independent "
                         "of the SymPy model)",
                         f"U at the goal = {mpmath.nstr(at, 8)}; U at 1e-3 and 1e-2 from it = "
                         f"{mpmath.nstr(near[0], 8)}, {mpmath.nstr(near[1], 8)} (U falls away "
                         "from the goal: a pole, not a minimum)", shares_code_with_finder=False)


@claim(
    id="potential.goal-minimum",
    source="§1.6 (the APF design goal); any [potential] family",
    statement=("Each goal (the dock and every fire) is a critical point of one robot's "
               "potential U, and a strict local minimum there, with the scenario's static "
               "repellers acting."),
)
def check_goal_minimum(ctx):
    scenario = ctx.scenario
    model = PotentialModel.from_scenario(scenario)
    im = interval_model(scenario)
    evidence: dict = {"family": model.family.describe()}
    if im.field_notes:
        # A navigation function is certified on its scale-free map (a positive multiple of
        # grad U whose Jacobian at the goal is a positive multiple of the Hessian).
        evidence["certified_on"] = list(im.field_notes)
    bad = []
    unknown = []
    poles: list[tuple[str, tuple, float]] = []
    minima: list[str] = []
    for label, goal, radius in _goals(scenario):
        g_exact = tuple(exact(v) for v in goal)
        pole = [r for r in model.repellers if r.center == goal and r.offset == 0]
        if pole:
            # A repeller centred on the goal: U = +inf there, so the goal is no minimum.
            poles.append((label, goal, radius))
            evidence[label] = {"pole_of": sorted({r.label for r in pole}),
                               "U_at_goal": "+inf"}
            continue
        grad = model.gradient.subs(model.substitutions(g_exact, g_exact))
        if any(v.has(sp.nan, sp.zoo, sp.oo, -sp.oo) for v in grad):
            unknown.append(f"{label}: U is not differentiable at the goal")
            evidence[label] = "not differentiable at the goal"
            continue
        grad = [sp.radsimp(v) for v in grad]
        if any(v != 0 for v in grad):
            bad.append((label, goal, "gradient", [str(v) for v in grad],
                        [float(v) for v in grad]))
            evidence[label] = {"grad_U": [float(v) for v in grad]}
            continue
        with interval_rounding():
            r = 1e-6 * max(1.0, abs(goal[0]), abs(goal[1]))
            box = ((goal[0] - r, goal[0] + r), (goal[1] - r, goal[1] + r))
            status, _ = krawczyk(im, box, goal)
            kind, _ = (classify_zero(im, box, goal) if status is Krawczyk.UNIQUE
                       else ("undecided", None))
        evidence[label] = {"grad_U": [0, 0], "krawczyk": status.value, "type": kind}
        if kind == "minimum":
            minima.append(label)
            continue
        if kind in ("saddle", "maximum"):
            bad.append((label, goal, kind, None, None))
        else:
            unknown.append(f"{label}: the interval Hessian could not certify the type")
    corrected = _rings_corrected(scenario, poles, minima, unknown, bad) if poles else None
    if bad:
        label, goal, what, grad_s, grad_f = bad[0]

        def recheck(w: Witness) -> RecheckResult:
            v = w.data["variables"]
            g = [Fraction(c) for c in v["goal_exact"]]
            if v["failure"] == "gradient":
                gx, gy = reference_gradient(scenario, g, g)
                norm = mpmath.sqrt(gx * gx + gy * gy)
                return RecheckResult(bool(norm > 1e-12), "mpmath reference potential, "
                                     "numerical differentiation",
                                     f"|grad U| at the goal = {mpmath.nstr(norm, 8)}")
            h = reference_hessian(scenario, g, g)
            det = h[0][0] * h[1][1] - h[0][1] ** 2
            ok = det < 0 if v["failure"] == "saddle" else (det > 0 and h[0][0] < 0)
            return RecheckResult(bool(ok), "mpmath reference Hessian",
                                 f"det H = {mpmath.nstr(det, 8)}, H_xx = "
                                 f"{mpmath.nstr(h[0][0], 8)}")

        w = Witness("critical_point" if what != "gradient" else "state", (
            {"point": list(goal), "goal": list(goal), "type": what,
             "enclosure": [[goal[0], goal[0]], [goal[1], goal[1]]],
             "variables": {"goal_exact": [str(exact(c)) for c in goal], "failure": what}}
            if what != "gradient" else
            {"variables": {"goal": list(goal), "goal_exact": [str(exact(c)) for c in goal],
                           "grad_U": grad_s, "grad_U_float": grad_f, "failure": what}}),
            recheck=recheck)
        msg = (f"at the {label} goal {list(goal)} grad U = ({grad_f[0]:.4g}, {grad_f[1]:.4g}) "
               "!= 0: the robot does not stop at its goal" if what == "gradient" else
               f"the {label} goal {list(goal)} is a {what}, not a minimum")
        return Verdict.refuted(msg, w, evidence=evidence, corrected=corrected)
    if poles:
        label, goal, _ = poles[0]
        names = ", ".join(p[0] for p in poles)
        rest = (f"; {', '.join(minima)}: certified strict local minim"
                f"{'a' if len(minima) > 1 else 'um'}" if minima else "")
        w = Witness("state", {"variables": {
            "goal": list(goal), "goal_exact": [str(exact(c)) for c in goal], "failure": "pole",
            "pole_of": evidence[label]["pole_of"]}},
            recheck=lambda w: _recheck_pole(w, scenario))
        return Verdict.refuted(
            f"{names}: {'each goal is' if len(poles) > 1 else 'the goal is'} a pole of U (a "
            "repeller is centred on it, so U = +inf there): a pole is not a minimum, and no "
            f"robot reaches it{rest}", w, evidence=evidence, corrected=corrected)
    if unknown:
        return Verdict.inconclusive("; ".join(unknown), reason="; ".join(unknown),
                                    evidence=evidence)
    hessian = ("interval Jacobian of the scale-free map kappa beta grad(gamma) - gamma "
               "grad(beta) (at the goal a positive multiple of the Hessian of U)"
               if im.field_notes else "interval Hessian")
    return Verdict.proved(f"grad U = 0 exactly at the {len(minima)} goal(s), and a Krawczyk "
                          f"box with a positive definite {hessian} proves each a strict "
                          "local minimum", evidence=evidence)


def _rings_corrected(scenario, poles, minima, unknown, bad) -> Corrected:
    """What the field has where a goal is a pole: the certified ring of minima around it,
    inside (or not) the goal's extinguishing radius."""
    rings = {label: (_ring(scenario, goal), radius) for label, goal, radius in poles}
    inside = [k for k, (ring, radius) in rings.items()
              if ring is not None and ring["radius_enclosure"][1] < radius]
    parts = []
    for label, (ring, radius) in rings.items():
        if ring is None:
            parts.append(f"{label}: no ring of minima certified")
        else:
            where = "inside" if label in inside else "not inside"
            lo, hi = ring["radius_enclosure"]
            parts.append(f"{label}: ring of radius {ring['radius']:.9g} (enclosure "
                         f"[{lo:.12g}, {hi:.12g}]), {where} its extinguishing radius {radius:g}")
    statement = ("Each goal that is not a repeller's pole is a strict local minimum of U; "
                 "around each goal that is a pole, U has a ring of (non-strict) local minima, "
                 "a circle around the goal inside the goal's extinguishing radius: the "
                 "minima a robot sent to that goal can come to rest on.")
    evidence = {"rings": {k: {**(ring or {}), "extinguishing_radius": radius}
                          for k, (ring, radius) in rings.items()},
                "strict_minima": list(minima)}
    if len(inside) == len(rings) and not unknown and not bad:
        return Corrected(statement, Verdict.proved(
            "; ".join(parts) + (f"; {', '.join(minima)}: certified strict local minim"
                                f"{'a' if len(minima) > 1 else 'um'}" if minima else ""),
            evidence=evidence))
    if not unknown and not bad and all(r is not None for r, _ in rings.values()):
        return Corrected(statement, Verdict.inconclusive(
            "; ".join(parts), reason="a certified ring does not lie inside the goal's "
            "extinguishing radius", evidence=evidence))
    return Corrected(statement, Verdict.inconclusive(
        "; ".join(parts), reason="; ".join(unknown) or "a ring or a goal was not certified"
        + (f" ({bad[0][0]} is a {bad[0][2]})" if bad else ""), evidence=evidence))
