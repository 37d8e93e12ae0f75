"""Sections 2.1.1, 2.1.3, 2.3 and 2.5: convergence, stability, LaSalle's invariant set and the
solutions of the equilibrium equation, decided with certified critical points.

Every goal of the scenario (each fire, then the dock) is analysed once and shared by the four
claims: :func:`apfcheck.equilibria.find_critical_points` (interval branch and prune, Krawczyk,
index check, mpmath re-validation) and basins of the gradient flow and of the simulator's
speed-capped update. A REFUTED verdict carries a certified, re-validated critical point.
"""

from __future__ import annotations

import math

from apfcheck.claims import Corrected, RecheckResult, Verdict, Witness, claim
from apfcheck.claims.evidence import CertifiedPoint
from apfcheck.equilibria import find_critical_points, scenario_goals
from apfcheck.equilibria.basins import basins
from apfcheck.equilibria.revalidate import revalidate_point
from apfcheck.potential.reference import reference_value
from apfcheck.scenario.tracing import traced_cache


def _basin_n(settings) -> int:
    # 2000 samples (quick) -> 11 x 11 starts, 5000 (ci) -> 17 x 17, deep -> 41 x 41.
    return int(min(41, max(9, math.sqrt(settings.search_samples) / 4)))


@traced_cache(maxsize=8)  # lru_cache that keeps the scenario keys read (sensitivity pass)
def _analysis(scenario, settings):
    out = []
    n = _basin_n(settings)
    for spec, goal in scenario_goals(scenario):
        report = find_critical_points(scenario, goal, settings=settings)
        flow = basins(scenario, goal, n=n, report=report, max_steps=settings.basin_flow_steps,
                      saddle_check_horizon=settings.saddle_check_horizon)
        disc = basins(scenario, goal, n=n, report=report, discrete=True)
        out.append((spec, goal, report, flow, disc))
    return tuple(out)


def _enlarged(report) -> bool:
    """Whether the enumeration's domain is more than the arena (a ring at the arena's edge)."""
    return len(report.domain) > 1


def _goal_evidence(entry) -> dict:
    spec, goal, report, flow, disc = entry
    out = {"goal": spec, "position": list(goal), "complete": report.complete,
           "index_sum": report.index_sum, "boundary_winding": report.boundary_winding,
           "undecided_boxes": len(report.undecided),
           "critical_points": [CertifiedPoint.of(cp) for cp in report.critical_points],
           "notes": list(report.notes), "certification_stats": dict(report.stats),
           "basins_gradient_flow": flow.summary(), "basins_discrete": disc.summary()}
    if _enlarged(report):
        # Only where it differs from the arena (a ring reaching the arena's edge).
        out["domain"] = [list(rect) for rect in report.domain]
    return out


def _usable(cp) -> bool:
    return bool(cp.certified and cp.revalidated)


def _witness(scenario, spec: str, goal, cp) -> Witness:
    data = CertifiedPoint.of(cp, goal=goal, goal_spec=spec).witness_data()

    def recheck(w: Witness) -> RecheckResult:
        # Independent of the SymPy/codac/numpy path: eq. (1)-(2) re-implemented in mpmath.
        d = w.data
        if "ring" in d:
            c, r = d["ring"]["center"], d["ring"]["radius"]
            width = d["ring"]["radius_enclosure"][1] - d["ring"]["radius_enclosure"][0]
            checks = [revalidate_point(scenario, (c[0] + r * math.cos(t), c[1] + r * math.sin(t)),
                                       d["goal"], d["type"], scale=width * 1e3, check_type=False)
                      for t in (0.5, 2.5, 4.5)]
            ok = all(x.ok for x in checks)
            return RecheckResult(ok, "mpmath 50-digit gradient of eq. (1)-(2) at 3 points of "
                                 "the ring", "; ".join(x.detail for x in checks))
        half = max(b - a for a, b in d["enclosure"]) / 2
        scale = half * max(1.0, max(abs(v) for v in d["hessian_eigenvalues"]))
        res = revalidate_point(scenario, d["point"], d["goal"], d["type"], scale=scale,
                               check_type=not d["on_switching_circle"])
        dist = math.dist(d["point"], d["goal"])
        return RecheckResult(bool(res.ok and dist > 1e-6), "mpmath 50-digit gradient and "
                             "Hessian of eq. (1)-(2) (independent implementation)",
                             res.detail + f"; distance to goal {dist:.4g}")

    return Witness("critical_point", data, recheck=recheck)


def _pick(scenario, analysis, kinds):
    """The first usable critical point of the first of ``kinds`` that has one, preferring the
    free space (where a robot body can be) over any kind: ``(spec, goal, cp, in_free_space)``,
    or None."""
    for free_only in (True, False):
        for kind in kinds:
            for spec, goal, report, _, _ in analysis:
                for cp in report.others():
                    if not _usable(cp) or not (cp.type == kind or (kind == "ring" and cp.ring)):
                        continue
                    if free_only and not _in_free_space(scenario, cp):
                        continue
                    return spec, goal, cp, free_only or _in_free_space(scenario, cp)
    return None


def _in_free_space(scenario, cp) -> bool:
    """The witness lies where a robot centre may stand (outside every robot-tree contact
    zone); for a ring, at 8 points around it."""
    import numpy as np

    from apfcheck.equilibria.grid import free_mask

    if cp.ring is not None:
        t = np.linspace(0, 2 * np.pi, 8, endpoint=False)
        pts = np.stack([cp.ring.center[0] + cp.ring.radius * np.cos(t),
                        cp.ring.center[1] + cp.ring.radius * np.sin(t)], axis=1)
        return bool(free_mask(scenario, pts).all())
    return bool(free_mask(scenario, np.asarray([cp.point]))[0])


def _strongest(scenario, analysis, *, include_minima: bool = True):
    """The strongest convergence witness, in this order: a certified false minimum, a ring
    of minima, a saddle whose basin (gradient flow, grid starts) has positive measure, a saddle
    no grid start reaches (measure zero), a maximum; only witnesses in the free space.

    Returns ``(spec, goal, cp, rank, trapped_fraction)`` or None."""
    from apfcheck.equilibria.basins import goal_radius

    ranks = ("false minimum", "ring of minima", "trapping saddle", "measure-zero saddle",
             "maximum")
    best = None
    for spec, goal, report, flow, _ in analysis:
        for cp in report.others():
            if not _usable(cp) or not _in_free_space(scenario, cp):
                continue
            frac = float(flow.fractions.get(report.critical_points.index(cp), 0.0))
            if cp.ring is not None and cp.ring.radial_type == "minimum":
                rank = 1
            elif cp.type == "minimum":
                near = math.dist(cp.point, goal) <= goal_radius(scenario, goal)
                if near:
                    continue
                rank = 0
            elif cp.type == "saddle":
                rank = 2 if frac > 0 else 3
            elif cp.type == "maximum":
                rank = 4
            else:
                continue
            if rank <= 1 and not include_minima:
                continue
            key = (rank, -frac)
            if best is None or key < best[0]:
                best = (key, (spec, goal, cp, ranks[rank], frac))
    return None if best is None else best[1]


def _describe_witness(cp, rank: str, frac: float, n_starts: int) -> str:
    where = (f"a ring of minima of radius {cp.ring.radius:.6g} around "
             f"({cp.ring.center[0]:.4g}, {cp.ring.center[1]:.4g})" if cp.ring else
             f"a certified {cp.type} at ({cp.point[0]:.6f}, {cp.point[1]:.6f})")
    if rank == "measure-zero saddle":
        return (f"{where}; only a measure-zero set of starts (its stable manifold) reaches it: "
                f"none of the {n_starts} grid starts of the gradient flow did")
    return f"{where}, in the free space, trapping {frac:.1%} of the grid starts of the flow"


def _basins_corrected(analysis, statement: str, settings) -> Corrected:
    rows = {e[0]: {"flow_goal_fraction": e[3].goal_fraction,
                   "discrete_goal_fraction": e[4].goal_fraction,
                   "flow_not_converged": e[3].stats["not_converged"],
                   "discrete_not_converged": e[4].stats["not_converged"]} for e in analysis}
    n = len(analysis[0][3].x) if analysis else 0
    budget = {"starts_per_goal": n * n, "grid": f"{n}x{n}", "goals": len(analysis),
              "flow_max_steps": settings.basin_flow_steps,
              "discrete_steps": analysis[0][4].steps if analysis else 0}
    stuck = [k for k, v in rows.items() if v["flow_not_converged"]]
    if stuck:
        return Corrected(statement, Verdict.inconclusive(
            f"gradient flow from some starts did not reach a certified critical point within "
            f"the step budget (goals {', '.join(stuck)})",
            reason=f"integration budget basin_flow_steps={settings.basin_flow_steps} exhausted",
            evidence={"basins": rows, "budget": budget}))
    means = {e[0]: e[3].stats.get("goal_fraction_means", "") for e in analysis}
    for k in rows:
        rows[k]["goal_fraction_means"] = means[k]
    text = "; ".join(f"{k}: flow {v['flow_goal_fraction']:.1%}, discrete "
                     f"{v['discrete_goal_fraction']:.1%}"
                     + (" (to the ring of minima around it; the goal is a pole and is never "
                        "reached)" if means[k].startswith("arrival on the ring") else "")
                     for k, v in rows.items())
    return Corrected(statement, Verdict.not_refuted(
        "every sampled free start of the gradient flow ended at a certified critical point; "
        f"fraction reaching the goal: {text}", budget=budget, evidence={"basins": rows}))


def _set_size(report) -> str:
    """The certified critical set of one goal in words: ``"3 critical points (1 minimum,
    2 saddles)"``."""
    kinds: dict[str, int] = {}
    for cp in report.critical_points:
        kind = "ring" if cp.ring else cp.type
        kinds[kind] = kinds.get(kind, 0) + 1
    n = len(report.critical_points)
    plural = {"minimum": "minima", "maximum": "maxima", "saddle": "saddles", "ring": "rings"}
    parts = ", ".join(f"{k} {plural.get(t, t) if k != 1 else t}"
                      for t, k in sorted(kinds.items()))
    return f"{n} critical point{'s' * (n != 1)}" + (f" ({parts})" if parts else "")


def _incomplete(analysis) -> list[str]:
    return [e[0] for e in analysis if not e[2].complete]


def _why(analysis, reason: str) -> str:
    """``reason``, followed by the work budget (Settings field and value) that stopped an
    enumeration, when one did."""
    spent = sorted({n for e in analysis for n in e[2].exhausted_budgets})
    return f"{reason}: {'; '.join(spent)}" if spent else reason


def _without_witness(analysis, proved: str, evidence: dict, corrected: Corrected, *,
                     incomplete: str = "enumeration incomplete") -> Verdict:
    """The verdict of a claim no certified critical point refutes: PROVED with ``proved`` when
    every goal's enumeration is complete, else INCONCLUSIVE, naming the incomplete goals."""
    missing = _incomplete(analysis)
    if missing:
        return Verdict.inconclusive(f"{incomplete} for {', '.join(missing)}",
                                    reason=_why(analysis, "undecided boxes or failed index check"),
                                    evidence=evidence, corrected=corrected)
    return Verdict.proved(proved, evidence=evidence, corrected=corrected)


@claim(
    id="thm1.convergence",
    source="§2.1.1 Theorem 1",
    statement=("With U_att convex and grad U_rep bounded, every trajectory of q' = -grad U "
               "converges to the goal q_g."),
    needs=("attractive:quadratic", "repulsive:khatib"),
)
def check_thm1_convergence(ctx):
    analysis = _analysis(ctx.scenario, ctx.settings)
    evidence = {"goals": [_goal_evidence(e) for e in analysis]}
    corrected = _basins_corrected(
        analysis, "Every gradient-flow trajectory converges to the certified critical set; "
        "the basins (fraction of free starts reaching the goal, for the flow and for the "
        "simulator's speed-capped update) are as listed.", ctx.settings)
    found = _strongest(ctx.scenario, analysis)
    if found is not None:
        spec, goal, cp, rank, frac = found
        n_starts = int(analysis[0][3].free.sum())
        pole = (" (the goal itself is a pole of U and no trajectory reaches it)"
                if cp.ring is not None else "")
        evidence["witness_rank"] = rank
        evidence["witness_trapped_fraction"] = frac
        return Verdict.refuted(
            f"goal {spec}: U has {_describe_witness(cp, rank, frac, n_starts)}{pole}; "
            "trajectories that reach it stay there and never reach q_g",
            _witness(ctx.scenario, spec, goal, cp), evidence=evidence, corrected=corrected)
    return _without_witness(analysis, "for every goal the goal is the only critical point in "
                            "the arena (certified complete enumeration)", evidence, corrected,
                            incomplete="no critical point other than the goal was certified, "
                            "but the enumeration is incomplete")


@claim(
    id="thm3.asymptotic-stability",
    source="§2.1.3 Theorem 3",
    statement=("With U bounded below and grad U Lipschitz, the APF system is asymptotically "
               "stable: it converges to an equilibrium q* with grad U(q*) = 0 that is "
               "asymptotically stable."),
    needs=("attractive:quadratic", "repulsive:khatib"),
)
def check_thm3_stability(ctx):
    analysis = _analysis(ctx.scenario, ctx.settings)
    evidence = {"goals": [_goal_evidence(e) for e in analysis]}
    minima = [(e[0], cp) for e in analysis for cp in e[2].critical_points
              if cp.type == "minimum" or (cp.ring and cp.ring.radial_type == "minimum")]
    ok_minima = [m for m in minima if _usable(m[1])]
    statement = ("Each certified strict local minimum is asymptotically stable (U - U(q*) is a "
                 "strict Lyapunov function on its Krawczyk box, where the interval Hessian is "
                 "positive definite); a ring of minima is asymptotically stable as a set; "
                 "saddles are unstable.")
    if minima and len(ok_minima) == len(minima):
        corrected = Corrected(statement, Verdict.proved(
            f"{len(ok_minima)} minima (or rings of minima) certified by interval Hessians and "
            "re-validated in mpmath", evidence={"minima": [
                CertifiedPoint.of(cp, goal_spec=s) for s, cp in ok_minima]}))
    else:
        corrected = Corrected(statement, Verdict.inconclusive(
            "some minimum is not certified or not re-validated", reason="certification gap",
            evidence={"minima": [CertifiedPoint.of(cp, goal_spec=s) for s, cp in minima]}))
    found = _strongest(ctx.scenario, analysis)
    if found is not None:
        spec, goal, cp, rank, frac = found
        n_starts = int(analysis[0][3].free.sum())
        why = {"false minimum": "the system settles at an equilibrium other than the goal, so "
                                "the goal is not globally asymptotically stable",
               "ring of minima": "its points are equilibria that are not isolated, hence not "
                                 "asymptotically stable, and trajectories converge to them",
               }.get(rank, "an equilibrium that is not stable; trajectories on its stable "
                           "manifold converge to it, so convergence to an equilibrium does "
                           "not give asymptotic stability")
        evidence["witness_rank"] = rank
        evidence["witness_trapped_fraction"] = frac
        return Verdict.refuted(
            f"goal {spec}: {_describe_witness(cp, rank, frac, n_starts)}: {why}",
            _witness(ctx.scenario, spec, goal, cp), evidence=evidence, corrected=corrected)
    return _without_witness(analysis, "every equilibrium is a certified strict minimum",
                            evidence, corrected)


def _joint_evidence(scenario, settings) -> dict:
    if not scenario.potential.robots_repel or not scenario.fires:
        return {"skipped": "robots do not repel each other in this scenario"}
    from apfcheck.equilibria.joint import joint_equilibria
    from apfcheck.errors import SolverFailure

    goal = tuple(map(float, scenario.fires[0].center))
    try:
        eqs = joint_equilibria(scenario, [goal, goal], n_starts=6, seed=settings.seed % 2**31)
    except SolverFailure as exc:
        return {"two_robots_share": "fire:1", "failed": str(exc)}
    return {"two_robots_share": "fire:1", "certified": False,
            "equilibria": [e.to_json_dict() for e in eqs[:4]],
            "note": "two robots sent to one goal cannot both stand on it: every joint "
                    "equilibrium has them at distance ~rho0 apart around it"}


@claim(
    id="lasalle.invariant-set",
    source="§2.5.2-2.5.3 (LaSalle's invariance principle)",
    statement=("The largest invariant set contained in {dV/dt = 0} is the goal configuration "
               "q_i = q_g, so every robot converges to its goal."),
    needs=("attractive:quadratic", "repulsive:khatib"),
)
def check_lasalle(ctx):
    analysis = _analysis(ctx.scenario, ctx.settings)
    evidence = {"goals": [_goal_evidence(e) for e in analysis],
                "joint_space": _joint_evidence(ctx.scenario, ctx.settings)}
    missing = _incomplete(analysis)
    # The identity {dV/dt = 0} = {grad U = 0} holds for every scenario; what this one adds is
    # how large each goal's invariant set is.
    sizes = "; ".join(f"{e[0]}: {_set_size(e[2])}" for e in analysis)
    statement = ("{dV/dt = 0} = {grad U = 0}, and every equilibrium is an invariant set, so "
                 "the largest invariant set in it is the whole certified critical set listed "
                 f"for each goal ({sizes}).")
    corrected = Corrected(statement, Verdict.proved(
        "the critical set of every goal is enumerated completely (index sum = boundary "
        "winding, no undecided box) and re-validated", evidence={"complete_goals": [
            e[0] for e in analysis], "critical_set_sizes": sizes})
        if not missing else Verdict.inconclusive(
            f"enumeration incomplete for {', '.join(missing)}",
            reason=_why(analysis, "undecided boxes or failed index check")))
    found = _pick(ctx.scenario, analysis, ("saddle", "minimum", "ring", "maximum"))
    if found is not None:
        spec, goal, cp, free = found
        evidence["witness_in_free_space"] = free
        where = ("in the free space" if free else
                 "inside a tree's body clearance, where no robot body can be (no certified "
                 "equilibrium lies in the free space)")
        return Verdict.refuted(
            f"goal {spec}: {{dV/dt = 0}} also contains the certified {cp.type} at "
            f"({cp.point[0]:.6f}, {cp.point[1]:.6f}), {where}: an equilibrium and hence an "
            "invariant set that is not the goal", _witness(ctx.scenario, spec, goal, cp),
            evidence=evidence, corrected=corrected)
    return _without_witness(analysis, "the goal is the only equilibrium for every goal",
                            evidence, corrected)


@claim(
    id="eq24.equilibrium-solutions",
    source="apfcheck finding on §2.3 eq. (24)-(25) (the paper states neither isolation nor a "
           "listing)",
    statement=("apfcheck finding: the solutions of eq. (24), F_x = F_y = 0, are the certified "
               "critical set listed for each goal (isolated points, plus circles of minima "
               "around a goal that itself repels), and the listing is complete."),
    needs=("attractive:quadratic", "repulsive:khatib"),
    kind="finding",
)
def check_eq24_solutions(ctx):
    analysis = _analysis(ctx.scenario, ctx.settings)
    evidence = {"goals": [_goal_evidence(e) for e in analysis]}
    rings = [{"goal": spec, "ring_radius": cp.ring.radius}
             for spec, _, report, _, _ in analysis for cp in report.critical_points
             if cp.ring is not None and _usable(cp)]
    if rings:
        spec = rings[0]["goal"]
        goal = next(g for sp_, g, *_ in analysis if sp_ == spec)
        # U itself is infinite at the goal; show its size 1e-4 away, in mpmath.
        evidence["U_reference_1e-4_from_goal"] = str(
            reference_value(ctx.scenario, (goal[0] + 1e-4, goal[1]), goal))
    evidence["non_isolated"] = rings
    verdict = _listing_verdict(analysis, evidence=evidence)
    radii = ", ".join(f"{r['ring_radius']:.9f}" for r in rings)
    tail = (f"; not isolated around repelling goals: circles of radius {radii}" if rings
            else "; every solution is isolated")
    if verdict.status.value == "PROVED":
        return Verdict.proved(verdict.message + tail, evidence=evidence)
    return Verdict.inconclusive(verdict.message + tail, reason=verdict.evidence["reason"],
                                evidence=evidence)


def _listing_verdict(analysis, *, evidence=None) -> Verdict:
    missing = _incomplete(analysis)
    unvalidated = [e[0] for e in analysis for cp in e[2].critical_points if not _usable(cp)]
    counts = ", ".join(f"{e[0]}: {len(e[2].critical_points)}" for e in analysis)
    evidence = evidence if evidence is not None else {
        "counts": {e[0]: len(e[2].critical_points) for e in analysis}}
    if missing or unvalidated:
        return Verdict.inconclusive(
            f"listing not complete (incomplete: {', '.join(missing) or '-'}; not re-validated: "
            f"{', '.join(sorted(set(unvalidated))) or '-'})",
            reason=_why(analysis, "undecided boxes, failed index check or failed re-validation"),
            evidence=evidence)
    wider = [e[0] for e in analysis if _enlarged(e[2])]
    where = (f"; {', '.join(wider)} listed on the arena joined with a square around the "
             "goal's ring, which reaches the arena's edge (U is defined past it)"
             if wider else "")
    return Verdict.proved(f"complete certified listing of the solutions ({counts}); index sum "
                          "= boundary winding for every goal; every point re-validated in "
                          f"mpmath{where}", evidence=evidence)
