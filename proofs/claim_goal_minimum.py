"""Every goal is a strict local minimum of the robot's potential, for any potential family."""

from __future__ import annotations

from fractions import Fraction

import mpmath
import sympy as sp

from apfcheck.claims import RecheckResult, Verdict, Witness, claim
from apfcheck.equilibria._codac import interval_rounding
from apfcheck.equilibria.certify import _classify, interval_model, krawczyk
from apfcheck.potential import PotentialModel, exact
from apfcheck.potential.reference import reference_gradient, reference_hessian


def _goals(scenario):
    out = [("dock", tuple(scenario.dock.center))]
    out += [(f"fire {k + 1}", tuple(f.center)) for k, f in enumerate(scenario.fires)]
    return out


@claim(
    id="potential.goal-minimum",
    source="§1.6 (the APF design goal); any [potential] family",
    statement=("Each goal (the dock and every fire) that is not itself a repeller's pole is a "
               "critical point of one robot's potential U, and a strict local minimum there, "
               "with the scenario's static repellers acting."),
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
    poles: list[str] = []
    for label, goal in _goals(scenario):
        g_exact = tuple(exact(v) for v in goal)
        grad = model.gradient.subs(model.substitutions(g_exact, g_exact))
        if any(r.center == goal and r.offset == 0 for r in model.repellers):
            poles.append(label)
            evidence[label] = "the goal is a repeller's pole (outside the statement)"
            continue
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
            kind, _ = _classify(im, box, goal) if status == "unique" else ("undecided", None)
        evidence[label] = {"grad_U": [0, 0], "krawczyk": status, "type": kind}
        if kind == "minimum":
            continue
        if kind in ("saddle", "maximum"):
            bad.append((label, goal, kind, None, None))
        else:
            unknown.append(f"{label}: the interval Hessian could not certify the type")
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
        return Verdict.refuted(msg, w, evidence=evidence)
    if unknown:
        return Verdict.inconclusive("; ".join(unknown), reason="; ".join(unknown),
                                    evidence=evidence)
    checked = len(_goals(scenario)) - len(poles)
    if not checked:
        return Verdict.inconclusive("every goal is a repeller's pole", reason="no goal is in "
                                    "the domain of U", evidence=evidence)
    skipped = f" ({', '.join(poles)}: the goal is a repeller's pole)" if poles else ""
    hessian = ("interval Jacobian of the scale-free map kappa beta grad(gamma) - gamma "
               "grad(beta) (at the goal a positive multiple of the Hessian of U)"
               if im.field_notes else "interval Hessian")
    return Verdict.proved(f"grad U = 0 exactly at the {checked} goal(s){skipped}, and a "
                          f"Krawczyk box with a positive definite {hessian} proves each a "
                          "strict local minimum", evidence=evidence)
