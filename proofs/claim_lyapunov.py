"""The scenario's own Lyapunov candidates (``[[lyapunov]]`` tables) along the APF closed loop."""

from __future__ import annotations

from fractions import Fraction

import mpmath

from apfcheck.claims import Corrected, RecheckResult, Verdict, Witness, claim
from apfcheck.equilibria.lyapunov import LyapunovStatus, check_lyapunov
from apfcheck.expr import evaluate_mpmath, parse_expression
from apfcheck.potential.reference import reference_gradient, reference_value
from apfcheck.scenario.families import lyapunov_variables


def _mp_closed_loop(scenario, table, state, goal):
    """(V, state derivative) at ``state`` in mpmath, from the independent reference potential
    and the candidate's syntax tree; no SymPy, no codac."""
    ell = mpmath.mpf(repr(float(scenario.robots.projection_distance)))
    uni = table.dynamics == "unicycle"
    tree = parse_expression(table.expression, key="lyapunov.expression",
                            variables=lyapunov_variables(table.dynamics)).tree

    def control(s):
        if uni:
            return s[0] + ell * mpmath.cos(s[2]), s[1] + ell * mpmath.sin(s[2])
        return s[0], s[1]

    def V(s):
        p = control(s)
        values = {"x": s[0], "y": s[1], "gx": goal[0], "gy": goal[1],
                  "U": reference_value(scenario, p, goal)}
        if uni:
            values["theta"] = s[2]
        return evaluate_mpmath(tree, values)

    p = control(state)
    gu = reference_gradient(scenario, p, goal)
    ux, uy = -gu[0], -gu[1]
    if not uni:
        return V, (ux, uy)
    c, s_ = mpmath.cos(state[2]), mpmath.sin(state[2])
    v = c * ux + s_ * uy
    return V, (v * c, v * s_, (-s_ * ux + c * uy) / ell)


@claim(
    id="lyapunov.decrease",
    source="scenario [[lyapunov]] tables",
    statement=("Each Lyapunov candidate V of the scenario decreases strictly along the APF "
               "closed loop (single integrator q' = -grad U, or the unicycle through its "
               "projection point), dV/dt < 0, on the free space of its region outside a small "
               "ball around the goal."),
    needs=("lyapunov",),
)
def check_lyapunov_decrease(ctx):
    scenario = ctx.scenario
    budget = ctx.settings.lyapunov_max_boxes
    results = [check_lyapunov(scenario, k, max_boxes=budget)
               for k in range(len(scenario.lyapunov))]
    evidence = {r.id: {"dynamics": r.dynamics, "status": r.status.value, "dV/dt": r.dvdt[:400],
                       "goal": list(r.goal), "region": list(r.region), "ball": r.ball,
                       "certified_sublevel": r.sublevel, "V_at_goal": r.V_goal,
                       "notes": list(r.notes), "stats": r.stats} for r in results}
    refuted = [r for r in results if r.status is LyapunovStatus.REFUTED]
    if refuted:
        r = refuted[0]
        table = next(t for t in scenario.lyapunov if t.id == r.id)

        def recheck(w: Witness) -> RecheckResult:
            data = w.data["variables"]
            state = [mpmath.mpf(Fraction(v).numerator) / Fraction(v).denominator
                     for v in data["state_exact"]]
            goal = [mpmath.mpf(repr(float(g))) for g in data["goal"]]
            with mpmath.workdps(40):
                V, f = _mp_closed_loop(scenario, table, state, goal)
                # The derivative of V along the flow, by mpmath's numerical differentiation.
                dv = mpmath.diff(lambda t: V([s + t * fi for s, fi in zip(state, f,
                                                                          strict=True)]), 0)
            return RecheckResult(bool(dv > 0), "mpmath: reference potential (eq. 1-2 restated "
                                 "per family), candidate evaluated from its syntax tree, dV/dt "
                                 "by numerical differentiation along the flow",
                                 f"dV/dt = {mpmath.nstr(dv, 12)} at {data['state']}")

        w = Witness("state", {"variables": {**r.witness, "candidate": r.id,
                                            "dynamics": r.dynamics}}, recheck=recheck)
        return Verdict.refuted(f"candidate {r.id!r} increases along the closed loop: dV/dt = "
                               f"{r.witness['dVdt']:.4g} > 0 at state {r.witness['state']}",
                               w, evidence=evidence)
    if all(r.status is LyapunovStatus.CERTIFIED for r in results):
        parts = [f"{r.id}: dV/dt < 0 certified on the free region outside a {r.ball:g}-ball "
                 f"around the goal ({r.certified_boxes} boxes)"
                 + (f"; certified sublevel set V < {r.sublevel:.4g}" if r.sublevel else "")
                 for r in results]
        return Verdict.proved("; ".join(parts), evidence=evidence)
    undecided = [r for r in results if r.status is not LyapunovStatus.CERTIFIED]
    corrected = None
    with_level = [r for r in undecided if r.sublevel is not None]
    if with_level and len(with_level) == len(undecided):
        corrected = Corrected(
            "dV/dt < 0 on the certified sublevel sets: " + "; ".join(
                f"{r.id}: the component of {{V < {r.sublevel:.4g}}} around the goal (V there "
                f"{r.V_goal:.3g})" for r in with_level),
            Verdict.proved("V decreases on every box of those sets outside the ball around "
                           "the goal, by interval branch and prune; they are regions of "
                           "attraction of that ball", evidence={
                               r.id: {"sublevel": r.sublevel, "V_at_goal": r.V_goal}
                               for r in with_level}))
    spent = [r.id for r in undecided if any(n.startswith("box budget ") for n in r.notes)]
    reason = ("boxes where dV/dt may vanish (critical points of U, where every gradient "
              "candidate has dV/dt = 0) or the interval budget ran out")
    if spent:
        reason += (f": box budget lyapunov_max_boxes={budget} exhausted for "
                   f"{', '.join(spent)}")
    return Verdict.inconclusive(
        "the sign of dV/dt could not be certified everywhere: " + "; ".join(
            f"{r.id}: {r.undecided} undecided box(es)" for r in undecided),
        reason=reason, evidence=evidence, corrected=corrected)
