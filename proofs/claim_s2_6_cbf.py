"""Section 2.6: control-barrier-function safety filters (forward invariance, feasibility,
liveness).

Parameters the paper leaves open, and their values here:
- ``alpha`` (linear form, preset ``paper``): the scenario's ``cbf.alpha`` (1.0 per unit time by
  default), the value ``apfcheck.sim`` uses for ``filter = "cbf"``; ``d_min`` = ``cbf.d_min``
  (2 robot radii by default); speed bound = ``robots.max_speed``.
- preset ``paper-code`` runs the Robotarium certificate (gamma h^3, gamma = 100, r = 0.17,
  nominal clipped to 0.2, no speed bound) on the projection points, mapped to unicycles.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from apfcheck.cbf import ROBOTARIUM_GAMMA, ROBOTARIUM_SAFETY_RADIUS, safety_filter
from apfcheck.cbf.closed_loop import closed_loop
from apfcheck.cbf.filter import clip_norm
from apfcheck.cbf.sampled import continuous_invariance, feasibility_at_zero, sampled_condition
from apfcheck.cbf.search import (
    find_deadlock,
    find_invariance_violation,
    mp_unicycle_barrier,
    reference_filter,
    stalled,
)
from apfcheck.claims import Corrected, RecheckResult, Verdict, Witness, claim
from apfcheck.scenario import dumps_scenario


def _filter_params(scenario) -> dict:
    """Form and gains the scenario's filter uses (robotarium for paper-code, linear else)."""
    if scenario.sim.filter == "robotarium":
        return {"form": "robotarium", "d_min": ROBOTARIUM_SAFETY_RADIUS,
                "alpha": ROBOTARIUM_GAMMA, "max_speed": None}
    return {"form": "linear", "d_min": scenario.cbf_d_min, "alpha": scenario.cbf.alpha,
            "max_speed": scenario.robots.max_speed}


def _head_on(scenario, a: float) -> float:
    """Min barrier of a head-on swap of two single integrators at alpha * dt = a."""
    dt = scenario.sim.dt
    vmax = scenario.robots.max_speed
    d_min = scenario.cbf_d_min
    r = closed_loop([[-0.5, 0.0], [0.5, 0.0]], [[0.5, 0.0], [-0.5, 0.0]],
                    steps=math.ceil(3 / (vmax * dt)), dt=dt, d_min=d_min, alpha=a / dt,
                    max_speed=vmax, nominal_limit=vmax)
    return float(r.barrier.min())


def _sampled_witness_state(a: float) -> dict:
    """Exact state and admissible input with h_k > 0 > h_{k+1} for a = alpha dt > 1."""
    a = sp.Rational(a).limit_denominator(1000)
    d_min = sp.Rational(11, 100)
    t_star = 4 * (a - 1) / a ** 2
    t = min(t_star / 2, sp.Rational(1, 2))
    r2 = d_min ** 2 / (1 - t)
    h = r2 - d_min ** 2
    # Relative velocity along -d at exactly the CBF boundary, dt = 1 (only a matters).
    dist = sp.sqrt(r2)
    w = -a * h / (2 * dist)  # component of w along d/|d|
    h_next = (dist + w) ** 2 - d_min ** 2
    return {"a": str(a), "d_min": str(d_min), "distance": str(sp.nsimplify(dist)),
            "h": str(h), "relative_speed_along_d": str(sp.nsimplify(w)),
            "h_next": str(sp.nsimplify(h_next)), "h_next_float": float(h_next)}


@claim(
    id="cbf.forward-invariance",
    source="§2.6, barrier constraint dh/dt + alpha h >= 0",
    statement=("Enforcing grad h^T u + alpha h >= 0 in the QP ensures that h never goes below "
               "zero, so robots keep at least d_min apart."),
    needs=("robots>=2",),
)
def check_forward_invariance(ctx):
    scenario = ctx.scenario
    ci = continuous_invariance()
    sc = sampled_condition()
    if not (ci.holds and sc.safe_for_a_le_1 and sc.unsafe_for_a_gt_1):
        return Verdict.inconclusive("a symbolic step did not reduce as expected",
                                    reason=f"continuous={ci}, sampled={sc}")
    dt = scenario.sim.dt
    evidence = {
        "basis": "lemma",
        "lemma": "comparison lemma (textbook; applied, not re-proved here)",
        "lemma_hypotheses": [
            "the QP solution u*(x) is locally Lipschitz in x (e.g. the active rows are "
            "linearly independent), so the closed loop x' = u*(x) has unique solutions",
            "a solution exists on the whole interval considered (no finite escape, the QP "
            "stays feasible along it; feasibility is cbf.feasibility)",
            "h is continuously differentiable along the solution",
        ],
        "lemma_hypotheses_checked": ("symbolic identities only (chain rule, the scalar "
                                     "comparison ODE); the Lipschitz and existence hypotheses "
                                     "are assumed, not verified"),
        "continuous_time": "d/dt h = grad h^T u (chain rule, simplified to 0); "
                           "d/dt(h e^{alpha t}) = e^{alpha t}(h' + alpha h) >= 0, so "
                           "h(t) >= h(0) e^{-alpha t}; Robotarium form: y' = -gamma y^3 has "
                           "y0/sqrt(1 + 2 gamma y0^2 t) > 0",
        "sampled_worst_case_h_next": str(sc.worst_case),
        "sampled_threshold_h_over_d2": str(sc.threshold),
        "sampled_condition": "alpha * dt <= 1 (single integrators, linear form, pairwise h)",
        "decentralised_note": "half shares per robot keep alpha*dt <= 1; the paper's literal "
                              "per-robot QP (full alpha h each) needs alpha*dt <= 1/2",
        "dt": dt,
    }
    a_values = (0.5, 1.0, 1.5)
    head_on = {str(a): _head_on(scenario, a) for a in a_values}
    evidence["linear_head_on_min_h_by_alpha_dt"] = head_on
    evidence["state_violating_at_a_1.5"] = _sampled_witness_state(1.5)
    if scenario.robots.dynamics != "unicycle":
        evidence.update(_cbf_episode(scenario))
        corrected = Corrected(
            f"For Euler-sampled single integrators with step dt = {dt:g}, h_(k+1) >= 0 for "
            f"every input the constraint admits iff alpha * dt <= 1 (alpha <= {1 / dt:g} "
            "here); for alpha * dt > 1 states just outside contact admit a violating input.",
            Verdict.proved(
                "SymPy: min h_(k+1) over admissible inputs is h(1 - a + a^2 h/(4|d|^2)), "
                ">= 0 for a <= 1 and < 0 for h/|d|^2 < 4(a - 1)/a^2 when a > 1; a head-on "
                f"swap gives min h {head_on}",
                evidence={"linear_head_on_min_h_by_alpha_dt": head_on}))
        return Verdict.proved(
            "by the comparison lemma (basis: lemma), in continuous time (x_dot = u): IF the QP "
            "solution is locally Lipschitz and solutions exist, h' >= -alpha h gives h(t) >= "
            "h(0) e^(-alpha t) > 0 (the chain-rule and comparison steps checked symbolically; "
            "the two hypotheses are assumed, not verified); sampled data needs alpha * dt <= 1",
            evidence=evidence, corrected=corrected)

    # paper-code: the Robotarium certificate on projection points, unicycle mapping and the
    # wheel cap applied after the filter, Euler steps of dt.
    if scenario.sim.filter != "robotarium":
        # The unicycle search below models the Robotarium certificate only; checking it here
        # would speak about a filter this scenario does not run.
        return Verdict.inconclusive(
            "continuous time PROVED (comparison lemma); the sampled unicycle loop is only "
            f"modelled with the Robotarium filter, and this scenario's filter is "
            f"{scenario.sim.filter!r}",
            reason=f"no sampled-data model for unicycles with filter {scenario.sim.filter!r}",
            evidence=evidence)
    rob = scenario.robots
    params = {"dt": dt, "d_min": ROBOTARIUM_SAFETY_RADIUS, "form": "robotarium",
              "alpha": ROBOTARIUM_GAMMA, "nominal_limit": rob.max_speed, "k_att": 2.0,
              "projection_distance": rob.projection_distance,
              "max_angular_speed": rob.max_angular_speed,
              "max_wheel_speed": rob.max_wheel_speed, "wheel_radius": rob.wheel_radius,
              "base_length": rob.base_length}
    episodes = min(4000, max(20, ctx.settings.search_samples // 25))
    steps = 60
    evidence["cubic_sampled_safe_below_h"] = 1 / math.sqrt(ROBOTARIUM_GAMMA * dt)
    evidence["cubic_note"] = ("single integrators: h_(k+1) >= 0 for every admissible input "
                              "whenever gamma dt h_k^2 <= 1 (the linear result with "
                              "a = gamma dt h_k^2)")
    found, worst = find_invariance_violation(n_robots=rob.count, episodes=episodes,
                                             steps=steps, seed=ctx.settings.seed, **params)
    evidence["search_min_h"] = worst
    evidence.update(_preset_episode(scenario))
    budget = {"episodes": episodes, "steps_per_episode": steps, "seed": ctx.settings.seed,
              "robots": f"2..{rob.count}", "nominal_limit": rob.max_speed,
              "starts": "random in [-0.4, 0.4]^2, pairs > 1.01 r, random headings and goals"}
    if found is None:
        return Verdict.not_refuted(
            "continuous time follows from the comparison lemma (basis: lemma; assuming a "
            "locally Lipschitz QP solution and existence of solutions); with the unicycle "
            "mapping and wheel cap after the filter, no step with h_k >= 0 > h_(k+1) in "
            f"{episodes} episodes",
            budget=budget, evidence=evidence)
    data = {"variables": {
        "axle": found.axle.tolist(), "headings": found.headings.tolist(),
        "u_filtered": found.u.tolist(), "u_nominal": found.u_nominal.tolist(),
        "h_before": found.h_before, "h_after": found.h_after, **params}}
    return Verdict.refuted(
        f"a safe state (h = {found.h_before:.3g}) whose filtered unicycle step ends at "
        f"h = {found.h_after:.3g} < 0: the wheel cap and |w| clip act after the filter",
        Witness("state", data, recheck=_recheck_violation), evidence=evidence)


def _preset_episode(scenario) -> dict:
    """Min barrier of the filter's own h over one full preset episode of apfcheck.sim."""
    try:
        from apfcheck.sim import simulate
    except ImportError:
        return {"preset_episode": "apfcheck.sim not available"}
    r = simulate(scenario, record=True)
    cp = r.control_points
    i, j = np.triu_indices(cp.shape[1], 1)
    d = cp[:, i] - cp[:, j]
    h = (d ** 2).sum(-1) - ROBOTARIUM_SAFETY_RADIUS ** 2
    return {"preset_episode_steps": int(r.steps_run),
            "preset_episode_min_h_control_points": float(h.min())}


def _cbf_episode(scenario) -> dict:
    """Min of ||p_i - p_j||^2 - (2 r)^2 over one preset episode of apfcheck.sim, filter "cbf"."""
    try:
        # The same episode as cbf.sampled-safety's (one cached run serves both claims).
        from apfcheck.proofs.claim_s3_simulation import filtered_episode
    except ImportError:
        return {"preset_episode": "apfcheck.sim not available"}
    r = filtered_episode(scenario, "cbf")
    return {"preset_episode_filter": f"cbf (apfcheck.sim: linear form, alpha = "
                                     f"{scenario.cbf.alpha:g}, {scenario.cbf.variant} QP, "
                                     "speed bound, trees)",
            "preset_episode_steps": int(r.steps_run),
            "preset_episode_min_h": float(np.min(r.min_barrier)),
            "preset_episode_filter_events": len(r.events_of("filter"))}


def _recheck_violation(witness: Witness) -> RecheckResult:
    v = witness.data["variables"]
    axle, th = np.array(v["axle"]), np.array(v["headings"])
    u = np.array(v["u_filtered"])
    points = axle + v["projection_distance"] * np.stack([np.cos(th), np.sin(th)], 1)
    u_ref = reference_filter(points, np.array(v["u_nominal"]), d_min=v["d_min"],
                             alpha=v["alpha"], form="robotarium")
    gap = float(np.abs(u_ref - u).max())
    before, after = mp_unicycle_barrier(
        axle, th, u_ref, dt=v["dt"], d_min=v["d_min"],
        projection_distance=v["projection_distance"], max_angular_speed=v["max_angular_speed"],
        max_wheel_speed=v["max_wheel_speed"], wheel_radius=v["wheel_radius"],
        base_length=v["base_length"])
    ok = gap < 1e-5 and before >= 0 and after < 0
    return RecheckResult(ok, "SLSQP re-solve of the certificate QP, then the unicycle step "
                             "re-implemented in mpmath (40 digits)",
                         f"|u_slsqp - u| = {gap:.2e}; h before {float(before):.6g}, "
                         f"after {float(after):.6g}")


@claim(
    id="cbf.feasibility",
    source="§2.6, QP formulation",
    statement=("The CBF quadratic program has a solution at every configuration inside the "
               "safe set (all h >= 0), with or without a speed bound ||u_i|| <= max_speed, "
               "obstacles and arena boundaries."),
)
def check_feasibility(ctx):
    scenario = ctx.scenario
    checks = feasibility_at_zero()
    if not all(checks.values()):
        return Verdict.inconclusive("SymPy could not confirm u = 0 is feasible",
                                    reason=str(checks))
    rob = scenario.robots
    n = rob.count
    r_safe = [t.radius + rob.radius for t in scenario.trees]
    obstacles = np.array([(*t.center, rs) for t, rs in zip(scenario.trees, r_safe,
                                                             strict=True)]).reshape(-1, 3)
    xmin, xmax, ymin, ymax = scenario.arena.bounds
    bounds = np.array([xmin + rob.radius, xmax - rob.radius, ymin + rob.radius,
                       ymax - rob.radius])
    rng = ctx.rng()
    samples = max(50, ctx.settings.search_samples // 20)
    counts: dict[str, int] = {}
    d_min = scenario.cbf_d_min
    for _ in range(samples):
        while True:
            p = rng.uniform(bounds[[0, 2]], bounds[[1, 3]], (n, 2))
            gaps = np.linalg.norm(p[:, None] - p[None], axis=2) + 10 * np.eye(n)
            obs_gap = np.linalg.norm(p[:, None] - obstacles[None, :, :2], axis=2) \
                - obstacles[None, :, 2]
            if gaps.min() >= d_min and (obs_gap.size == 0 or obs_gap.min() >= 0):
                break
        u_nom = rng.normal(scale=rob.max_speed, size=(n, 2))
        for form, variant, speed in (("linear", "centralised", rob.max_speed),
                                     ("linear", "decentralised", rob.max_speed),
                                     ("linear", "centralised", None),
                                     ("robotarium", "centralised", rob.max_speed)):
            r = safety_filter(p, u_nom, d_min=d_min, alpha=scenario.cbf.alpha if form == "linear"
                              else ROBOTARIUM_GAMMA, max_speed=speed, obstacles=obstacles,
                              bounds=bounds, form=form, variant=variant)
            key = f"{form}/{variant}/{'speed' if speed else 'nospeed'}:{r.status}"
            counts[key] = counts.get(key, 0) + 1
    # Just outside the safe set a speed bound can make the QP infeasible; the filter then stops.
    outside = safety_filter([[0.0, 0.0], [0.08, 0.0]], [[0.0, 0.0], [0.0, 0.0]], d_min=0.11,
                            alpha=10.0, max_speed=rob.max_speed)
    evidence = {"symbolic": checks, "sampled_configurations": samples,
                "statuses": counts,
                "outside_safe_set_example": {
                    "positions": [[0.0, 0.0], [0.08, 0.0]], "d_min": 0.11, "alpha": 10.0,
                    "max_speed": rob.max_speed, "status": outside.status,
                    "events": [e.detail for e in outside.events]}}
    solved = sum(c for k, c in counts.items() if k.endswith((":optimal", ":optimal_inaccurate")))
    total = sum(counts.values())
    tail = (f"all {total} sampled solves succeeded" if solved == total else
            f"{total - solved} of {total} sampled solves fell back although u = 0 was "
            "feasible (solver failures, recorded as events)")
    return Verdict.proved(
        "u = 0 satisfies every row (it reduces to kappa(h) >= 0) and every speed cone "
        "wherever all h >= 0, checked symbolically for the linear, Robotarium and "
        f"decentralised rows; {tail}", evidence=evidence)


#: The size of each robot's displacement in a jittered re-run of a liveness rest point (how
#: many re-runs is the work budget ``Settings.liveness_jitters``).
LIVENESS_JITTER_SIZE = 1e-3
#: Where on the segment between two goals a constructed swap is centred, tried in this order.
_SWAP_FRACTIONS = ((1, 2), (2, 5), (3, 5), (3, 10), (7, 10), (1, 5), (4, 5), (1, 10), (9, 10))
#: What the liveness check feeds the filter: the scenario's own nominal, never a stand-in.
NOMINAL = ("the scenario's own APF nominal: -grad U of apfcheck.sim (its trees, fires where "
           "they repel, robot-robot repulsion where it is on) toward each robot's goal, scaled "
           "to norm robots.max_speed")


def _loop_params(scenario) -> dict:
    """The filtered loop of ``scenario``: its filter's form and gains (the §2.6 linear form
    with the trees where it runs none, as ``apfcheck.sim``'s ``cbf`` filter), its speed and
    step, and its robots' dynamics.  JSON-able; the nominal is passed separately."""
    fp = _filter_params(scenario)
    rob = scenario.robots
    params = {"dt": scenario.sim.dt, "d_min": fp["d_min"], "alpha": fp["alpha"],
              "form": fp["form"], "max_speed": fp["max_speed"], "nominal_limit": rob.max_speed}
    if fp["form"] == "linear" and scenario.trees:
        params["obstacles"] = [[t.center[0], t.center[1], t.radius + rob.radius]
                               for t in scenario.trees]
    if rob.dynamics == "unicycle":
        params |= {"dynamics": "unicycle", "projection_distance": rob.projection_distance,
                   "max_angular_speed": rob.max_angular_speed,
                   "max_wheel_speed": rob.max_wheel_speed, "wheel_radius": rob.wheel_radius,
                   "base_length": rob.base_length}
    return params


def _apf_nominal(scenario):
    """``(points, goals) -> -grad U`` of the scenario, as ``apfcheck.sim`` computes it."""
    from apfcheck.sim.controller import apf_force

    def nominal(p, goals):
        u = apf_force(scenario, p, goals)
        # A robot on a pole has no direction; the simulator holds it still.
        return np.where(np.isfinite(u), u, 0.0)

    return nominal


def _horizon(goals, params) -> int:
    """Long horizon: three times the steps to cross twice the largest goal separation."""
    span = float(np.max(np.linalg.norm(goals[:, None] - goals[None], axis=2)))
    return math.ceil(3 * 2 * span / (params["nominal_limit"] * params["dt"])) + 20


def _fate(start, goals, params, steps, *, nominal, rest=None) -> dict:
    """Run the filtered loop for ``steps`` steps and say whether it ends at rest away from the
    goals.  It runs in pieces (headings carried over) and stops early once every robot is
    within d_min / 100 of its goal, or, given ``rest``, once every robot is d_min away from
    its place there: it has left that rest point."""
    piece = max(40, math.ceil(steps / 6))
    p, done, traces = np.asarray(start, dtype=float), 0, []
    headings = None
    while done < steps:
        n = min(piece, steps - done)
        r = closed_loop(p, goals, steps=n, nominal=nominal, headings=headings, **params)
        traces.append(r.points if not traces else r.points[1:])
        p, done, headings = r.points[-1], done + n, r.headings[-1] if r.headings is not None \
            else None
        if float(np.linalg.norm(p - goals, axis=1).max()) <= 1e-2 * params["d_min"]:
            break
        if rest is not None and float(np.linalg.norm(p - rest, axis=1).min()) > params["d_min"]:
            break
    points = np.concatenate(traces)
    ok, speed, gap = stalled(points, goals, dt=params["dt"], window=20,
                             speed_tol=1e-2 * params["nominal_limit"], goal_tol=params["d_min"])
    d = points[-1][:, None] - points[-1][None]
    h = np.sum(d ** 2, axis=-1)[np.triu_indices(len(goals), 1)] - params["d_min"] ** 2
    return {"at_rest_away_from_goals": ok, "final_speed": speed, "goal_gap": gap,
            "final_min_h": float(h.min()) if h.size else float("inf"), "steps_run": done}


def _rational(v: float) -> sp.Rational:
    # Short rationals (to 1e-12) for goals given as floats; the witness states what it uses.
    return sp.nsimplify(float(v), rational=True, tolerance=1e-12)


def _exact_swap(scenario, goal_i, goal_j, center, params) -> dict | None:
    """Two robots sent to ``goal_i`` and ``goal_j``, placed d_min apart around ``center`` on
    the line of the goals (robot i on j's side): is it an exact rest point of the filtered
    loop with the scenario's own nominal?  (All arguments exact; the nominal is the SymPy
    joint potential of two robots of the scenario, with its static repellers.)

    At h = 0 the pair row reads a.u >= 0 for every alpha (kappa(0) = 0), so u* = 0 is optimal
    iff -2 u_nom = lambda a with lambda >= 0 (convex QP, KKT suffices); other rows (trees,
    speed) are slack at u = 0.  Returns None when the scenario has no exact joint model."""
    from apfcheck.errors import InvalidArgument
    from apfcheck.potential import JointPotentialModel

    try:
        jm = JointPotentialModel.from_scenario(scenario, n_robots=2)
    except InvalidArgument:
        return None
    gi, gj, m = sp.Matrix(goal_i), sp.Matrix(goal_j), sp.Matrix(center)
    d_min = sp.nsimplify(params["d_min"], rational=True)
    e = (gj - gi) / sp.sqrt(((gj - gi).T * (gj - gi))[0])
    pi, pj = m + e * d_min / 2, m - e * d_min / 2
    values = dict(zip(jm.positions, [*pi, *pj], strict=True))
    values |= dict(zip(jm.goals, [*gi, *gj], strict=True))
    grad = [g.subs(values) for g in jm.gradient]
    base = {"positions": [[float(v) for v in pi], [float(v) for v in pj]],
            "positions_exact": [[str(v) for v in pi], [str(v) for v in pj]],
            "goals": [[float(v) for v in gi], [float(v) for v in gj]]}
    if any(g.has(sp.nan, sp.zoo, sp.oo, -sp.oo) for g in grad):
        # d_min apart is a pole of the pair term (surface distance with d_min = 2 r): the
        # nominal has no value there, so nothing is certified at this swap.
        return {**base, "h": "0", "lambda": None, "lambda_float": None,
                "stationarity_residual": None, "u_nominal": None, "kkt_rest": False,
                "pole": "d_min apart is a pole of the robot-robot term: the nominal is "
                        "undefined there"}
    grad = [sp.radsimp(sp.nsimplify(g)) for g in grad]
    lim = sp.nsimplify(params["nominal_limit"], rational=True)

    def clipped(u):
        n = sp.sqrt((u.T * u)[0])
        return u * lim / n if float(n) > float(lim) else u

    ui = clipped(-sp.Matrix(grad[:2]))
    uj = clipped(-sp.Matrix(grad[2:]))
    d = pi - pj
    h = sp.simplify((d.T * d)[0] - d_min ** 2)
    a = sp.Matrix([*(2 * d), *(-2 * d)])  # the pair row a.u >= -kappa(h)
    u_nom = sp.Matrix([*ui, *uj])
    lam = sp.simplify(-2 * (u_nom.T * a)[0] / (a.T * a)[0])
    residual = [sp.simplify(v) for v in (-2 * u_nom - lam * a)]
    return {**base, "h": str(h), "lambda": str(lam), "lambda_float": float(lam),
            "stationarity_residual": [str(v) for v in residual],
            "u_nominal": [[float(v) for v in ui], [float(v) for v in uj]],
            "kkt_rest": bool(h == 0 and lam >= 0 and all(v == 0 for v in residual)
                             and any(v != 0 for v in u_nom))}


def _free_of_repellers(scenario, points, params) -> bool:
    """Every point (and, for unicycles, its axle behind it facing along the segment) lies in
    the free space, out of reach of every static repeller: there the scenario's field is the
    attraction and the robot-robot term alone."""
    from apfcheck.equilibria.grid import free_mask
    from apfcheck.potential import static_repellers

    pts = np.asarray(points, dtype=float)
    ell = params.get("projection_distance", 0.0) if params.get("dynamics") == "unicycle" else 0.0
    xmin, xmax, ymin, ymax = scenario.arena.bounds
    margin = scenario.robots.radius + ell
    if np.any(pts[:, 0] < xmin + margin) or np.any(pts[:, 0] > xmax - margin) \
            or np.any(pts[:, 1] < ymin + margin) or np.any(pts[:, 1] > ymax - margin):
        return False
    if not free_mask(scenario, pts).all():
        return False
    return all(float(np.min(np.hypot(*(pts - np.asarray(r.center)).T))) > r.offset + r.rho0 + ell
               for r in static_repellers(scenario))


def _scenario_swap(scenario, params) -> dict | None:
    """The scenario's own swap: two of its robots sent to two of its goals (the dock and a
    fire first, then two fires), d_min apart on the segment between the goals, at the first
    place out of every static repeller's reach.  None when no pair of goals leaves room."""
    from apfcheck.equilibria import scenario_goals

    goals = list(scenario_goals(scenario))
    dock = [g for g in goals if g[0] == "dock"]
    fires = [g for g in goals if g[0] != "dock"]
    pairs = [(d, f) for d in dock for f in fires]
    pairs += [(a, b) for k, a in enumerate(fires) for b in fires[k + 1:]]
    d_min = params["d_min"]
    for (la, ga), (lb, gb) in pairs:
        ga_x, gb_x = [_rational(v) for v in ga], [_rational(v) for v in gb]
        axis = np.subtract(gb, ga)
        length = float(np.hypot(*axis))
        if length <= 2 * d_min:
            continue
        e = axis / length
        for num, den in _SWAP_FRACTIONS:
            t = sp.Rational(num, den)
            m = [ga_x[k] + t * (gb_x[k] - ga_x[k]) for k in range(2)]
            mf = np.array([float(v) for v in m])
            if not _free_of_repellers(scenario, [mf + e * d_min / 2, mf - e * d_min / 2],
                                      params):
                continue
            rest = _exact_swap(scenario, ga_x, gb_x, m, params)
            if rest is None:
                return None
            return {**rest, "goal_labels": [la, lb], "center": [float(v) for v in m],
                    "center_exact": [str(v) for v in m], "fraction": str(t)}
    return None


def _filtered_at(scenario, rest, params) -> list:
    """The filter's answer u* at a swap, with the scenario's nominal (apfcheck.cbf)."""
    p, goals = np.array(rest["positions"]), np.array(rest["goals"])
    u_nom = clip_norm(_apf_nominal(scenario)(p, goals), params["nominal_limit"])
    r = safety_filter(p, u_nom, d_min=params["d_min"], alpha=params["alpha"],
                      form=params["form"], max_speed=params["max_speed"],
                      obstacles=params.get("obstacles"))
    return np.asarray(r.u, dtype=float).tolist()


def _swap_words(rest) -> str:
    a, b = rest["goal_labels"]
    return (f"two robots sent to {a} and {b} (the scenario's own goals), {rest['d_min']:g} "
            "apart on the segment between them, in free space and out of every static "
            "repeller's reach")


@claim(
    id="cbf.liveness",
    source="§2.6 'In a nutshell' (robots follow nominal commands unless a constraint is "
           "about to be violated) with §2.5 convergence",
    statement=("With the safety filter, each robot still reaches its goal: the filter never "
               "holds robots still away from their goals."),
    needs=("robots>=2",),
)
def check_liveness(ctx):
    scenario = ctx.scenario
    params = _loop_params(scenario)
    nominal = _apf_nominal(scenario)
    # The lemma is general; what this scenario adds is its own filter: which kappa, which
    # d_min, so the rest points it allows are at a distance a reader can check.
    h_sym = sp.Symbol("h")
    kappa = (params["alpha"] * h_sym if params["form"] == "linear"
             else params["alpha"] * h_sym ** 3)
    kkt_statement = (
        "The filtered loop can rest away from the goals only on the boundary of the safe set: "
        "a rest point u* = 0 with u_nom != 0 needs an active row at u = 0, i.e. kappa(h) = 0, "
        "i.e. h = 0, with -2 u_nom in the cone of the active rows. For this scenario's filter "
        f"({params['form']} form, kappa(h) = {kappa}) that is robots exactly d_min = "
        f"{params['d_min']:g} apart.")
    kkt_proof = Verdict.proved(
        "KKT: 0 = 2(0 - u_nom) + A^T lambda needs some lambda > 0 on a row active at u = 0, "
        f"whose slack is kappa(h); kappa(h) = {kappa} = 0 iff h = 0 (SymPy solve: "
        f"{sp.solve(kappa, h_sym)})")
    evidence: dict = {"nominal": NOMINAL, "loop": params}
    swap = _scenario_swap(scenario, params)
    if swap is not None:
        swap["d_min"] = params["d_min"]
        evidence["scenario_swap"] = {k: v for k, v in swap.items() if k != "positions_exact"}
        if swap["kkt_rest"]:
            return _rest_point_verdict(ctx, swap, params, nominal, evidence,
                                       Corrected(kkt_statement, Verdict.proved(
                                           kkt_proof.message, evidence={"witness_h": "0"})))
        if swap["u_nominal"] is not None:
            swap["u_filtered"] = _filtered_at(scenario, swap, params)
            evidence["scenario_swap"]["u_filtered"] = swap["u_filtered"]
    # No rest point where the scenario's own robots would jam: search with its nominal.
    examples = ctx.settings.hypothesis_max_examples
    xmin, xmax, ymin, ymax = scenario.arena.bounds
    from apfcheck.equilibria.grid import free_mask

    loop = {k: v for k, v in params.items() if k not in ("dt", "d_min", "alpha", "form",
                                                         "max_speed", "nominal_limit")}
    found, tried = find_deadlock(
        max_robots=scenario.robots.count, max_examples=examples, seed=ctx.settings.seed,
        dt=params["dt"], d_min=params["d_min"], alpha=params["alpha"], form=params["form"],
        max_speed=params["max_speed"], nominal_limit=params["nominal_limit"],
        k_att=scenario.potential.k_att, center=((xmin + xmax) / 2, (ymin + ymax) / 2),
        admissible=lambda pts: bool(free_mask(scenario, pts).all()), nominal=nominal, **loop)
    budget = {"hypothesis_examples": examples, "tried": tried, "seed": ctx.settings.seed,
              "scenes": "2..N robots on a circle around the arena centre, antipodal goals, "
                        "jittered angles, starts and goals in the free space",
              "nominal": NOMINAL}
    evidence["search_budget"] = budget
    no_swap = _no_swap_words(swap)
    if found is None:
        return Verdict.not_refuted(
            f"{no_swap}; the search with the scenario's nominal found no stalled filtered "
            f"loop ({tried} scenes)", budget=budget,
            evidence={k: v for k, v in evidence.items() if k != "search_budget"},
            corrected=Corrected(kkt_statement, kkt_proof))
    horizon = max(_horizon(found.goals, params), 4 * found.steps)
    candidate = {"start": found.start.tolist(), "goals": found.goals.tolist(),
                 "steps_of_search": found.steps, "long_horizon_steps": horizon,
                 **_fate(found.start, found.goals, params, horizon, nominal=nominal)}
    evidence["search_candidate"] = candidate
    rest = None
    if len(found.start) == 2 and _collinear(found):
        goals = [[_rational(v) for v in g] for g in found.goals]
        center = [(goals[0][k] + goals[1][k]) / 2 for k in range(2)]
        rest = _exact_swap(scenario, goals[0], goals[1], center, params)
    if rest is not None and rest["kkt_rest"] and _free_of_repellers(scenario, rest["positions"],
                                                                    params):
        rest |= {"goal_labels": ["the search's goal 1", "the search's goal 2"],
                 "d_min": params["d_min"]}
        return _rest_point_verdict(ctx, rest, params, nominal, evidence,
                                   Corrected(kkt_statement, Verdict.proved(
                                       kkt_proof.message, evidence={"witness_h": "0"})))
    if candidate["at_rest_away_from_goals"]:
        return Verdict.inconclusive(
            f"{no_swap}; the search found a stall that stays at rest over the long horizon but "
            "is not a two-robot collinear swap in free space, for which the exact KKT "
            "certificate is built", reason="no exact rest-point certificate for this shape",
            evidence=evidence)
    return Verdict.not_refuted(
        f"{no_swap}; the stall the search found after {tried} examples is not a rest point: "
        f"over a {horizon}-step horizon it ends {candidate['goal_gap']:.3g} from the goals at "
        f"speed {candidate['final_speed']:.2e}", budget=budget,
        evidence={k: v for k, v in evidence.items() if k != "search_budget"},
        corrected=Corrected(kkt_statement, kkt_proof))


def _collinear(found) -> bool:
    """Robot 0 starts on the line of the two goals (to rounding)."""
    gf, s0 = np.asarray(found.goals, dtype=float), np.asarray(found.start[0], dtype=float)
    axis, off = gf[1] - gf[0], s0 - gf[0]
    return abs(axis[0] * off[1] - axis[1] * off[0]) <= 1e-12 * max(1.0, float(axis @ axis))


def _no_swap_words(swap) -> str:
    if swap is None:
        return ("the scenario leaves no room for a swap of two robots between two of its goals "
                "out of every repeller's reach")
    if swap["u_nominal"] is None:
        return (f"with the scenario's own APF nominal there is no rest point at its swap: "
                f"{_swap_words(swap)}, sit on a pole of the robot-robot term (the nominal is "
                "undefined there)")
    u = swap.get("u_filtered")
    shown = "" if u is None else (" and the filter passes u* = (" + "), (".join(
        ", ".join(f"{c:.5g}" for c in row) for row in u) + ")")
    why = ("the nominal pushes them apart" if swap["lambda_float"] < 0 else
           "the nominal is not along the line of the pair")
    return (f"with the scenario's own APF nominal there is no rest point at its swap: "
            f"{_swap_words(swap)}, get u_nom = (" + "), (".join(
                ", ".join(f"{c:.5g}" for c in row) for row in swap["u_nominal"])
            + f") (KKT multiplier {swap['lambda']}: {why}){shown}")


def _rest_point_verdict(ctx, rest, params, nominal, evidence, corrected) -> Verdict:
    """REFUTED at an exact rest point, with the perturbation test (jittered re-runs)."""
    rng = ctx.rng()
    p_rest, goals = np.array(rest["positions"]), np.array(rest["goals"])
    jitter_steps = _horizon(goals, params)
    fates = []
    jitters = ctx.settings.liveness_jitters
    for _ in range(jitters):
        ang = rng.uniform(0, 2 * math.pi, len(p_rest))
        start = p_rest + LIVENESS_JITTER_SIZE * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        fates.append(_fate(start, goals, params, jitter_steps, nominal=nominal, rest=p_rest))
    stuck = sum(f["at_rest_away_from_goals"] for f in fates)
    perturbation = {"jitters": jitters, "size": LIVENESS_JITTER_SIZE,
                    "steps": jitter_steps, "still_at_rest": stuck,
                    "left_the_rest_point": sum(not f["at_rest_away_from_goals"] for f in fates),
                    "steps_run": [f["steps_run"] for f in fates]}
    evidence["perturbation"] = perturbation
    kind = ("it survives perturbation" if stuck else
            "a non-generic (measure-zero) witness: none of the jittered runs stays at rest")
    data = {"variables": {**{k: v for k, v in rest.items() if k != "lambda_float"}, **params,
                          "h": rest["h"], "nominal": NOMINAL,
                          "scenario_toml": dumps_scenario(ctx.scenario),
                          "perturbation": perturbation}}
    gap = float(np.linalg.norm(p_rest - goals, axis=1).max())
    return Verdict.refuted(
        f"{_swap_words(rest)}: an exact rest point of the filtered loop with the scenario's "
        f"own APF nominal, {gap:.3f} from their goals (h = 0, u* = 0, KKT multiplier "
        f"{rest['lambda']}); it is one for every alpha, since at h = 0 the pair row reads "
        f"a.u >= 0 whatever alpha is; {kind} ({stuck} of {jitters} jitters of size "
        f"{LIVENESS_JITTER_SIZE:g} stay at rest, each run until it left the rest point or for "
        f"{jitter_steps} steps)",
        Witness("state", data, recheck=_recheck_deadlock), evidence=evidence,
        corrected=corrected)


def _recheck_deadlock(witness: Witness) -> RecheckResult:
    """SLSQP re-solve of the filter QP at the rest point, with the nominal recomputed by the
    reference force of apfcheck.replay (no apfcheck.cbf solver, no generated force): u* = 0;
    and the robots are clear of every tree's rows (their slack is positive at u = 0)."""
    from apfcheck.replay import apf_velocity
    from apfcheck.scenario import loads_scenario

    v = witness.data["variables"]
    s = loads_scenario(v["scenario_toml"])
    p = np.array(v["positions"], dtype=float)
    goals = np.array(v["goals"], dtype=float)
    u_nom = np.array([apf_velocity(s, p[i], goals[i], p, i) for i in range(len(p))])
    norms = np.linalg.norm(u_nom, axis=1)
    big = norms > v["nominal_limit"]
    u_nom[big] *= (v["nominal_limit"] / norms[big])[:, None]
    u = reference_filter(p, u_nom, d_min=v["d_min"], alpha=v["alpha"], form=v["form"],
                         max_speed=v["max_speed"])
    h = float(np.sum((p[0] - p[1]) ** 2) - v["d_min"] ** 2)
    clear = min((float(np.hypot(*(q - np.asarray(t[:2])))) - t[2]
                 for t in v.get("obstacles", ()) for q in p), default=math.inf)
    speed = float(np.abs(u).max())
    nominal = float(np.linalg.norm(u_nom, axis=1).max())
    ok = speed <= 1e-6 * v["nominal_limit"] and abs(h) <= 1e-12 and nominal > 0 and clear > 0
    return RecheckResult(ok, "SLSQP re-solve of the filter QP at the rest point (independent "
                             "of the Clarabel/active-set solver of apfcheck.cbf), nominal from "
                             "the reference force of apfcheck.replay",
                         f"|u*| = {speed:.2e} with |u_nom| = {nominal:.3g} and h = {h:.2e}"
                         + (f"; tree rows slack (clearance {clear:.3g} > 0)"
                            if math.isfinite(clear) else ""),
                         shares_code_with_finder=False)
