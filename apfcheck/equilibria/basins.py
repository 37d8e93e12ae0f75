"""Basins of attraction: where each start of a grid ends, under the gradient flow and under the
simulator's discrete speed-capped update.

The gradient flow ``q' = -grad U`` is integrated by explicit Euler with a per-point step
``min(h0, 0.9 / |H|)`` (stable for the local curvature) and a length cap; a positive rescaling
of time does not change the flow's orbits, so this traces the same paths. The discrete update
is the simulator's ``q_{k+1} = q_k + dt * sat(-grad U, max_speed)``, at the scenario's ``dt``.
Each end point is labelled with the certified critical point (or ring) it reached.

A stop near a saddle or a maximum is not taken as an arrival: a slow passage close to a saddle
looks the same over a few steps.  For the gradient flow every start that stopped near a saddle
or maximum is continued with :func:`scipy.integrate.solve_ivp` over a long horizon
(``saddle_check_horizon``, a :class:`~apfcheck.settings.Settings` budget the claims pass) and
labelled where that continuous flow ends.  When the goal is a
pole of U (a repelling fire) no start reaches the goal itself; ``stats["goal_fraction_means"]``
then says the fraction counts arrival on the ring of minima around it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from apfcheck.equilibria.grid import free_mask
from apfcheck.errors import InvalidArgument

__all__ = ["BasinMap", "basins", "goal_radius", "is_goal_like"]


@dataclass(frozen=True, eq=False)
class BasinMap:
    """Which critical point each start of an ``n x n`` grid reaches.

    ``labels`` (n, n) holds an index into ``critical_points``, or -1 for a start outside the
    free space or one that did not reach any critical point within ``steps``. ``final``
    (n, n, 2) holds the end positions. ``goal_fraction`` is the fraction of free starts that
    end at a minimum (or ring of minima) lying within ``goal_radius`` of the goal; the fraction
    merely within that radius at the end is in ``stats``.
    """

    goal: tuple[float, float]
    x: np.ndarray
    y: np.ndarray
    labels: np.ndarray
    free: np.ndarray
    final: np.ndarray
    critical_points: tuple
    goal_fraction: float
    goal_radius: float
    converged_fraction: float
    fractions: Mapping[int, float]
    discrete: bool
    dt: float | None
    steps: int
    stats: Mapping[str, Any] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """JSON-able summary (no arrays)."""
        return {"mode": "discrete" if self.discrete else "gradient_flow", "n": len(self.x),
                "dt": self.dt, "steps": self.steps, "free_starts": int(self.free.sum()),
                "goal_fraction": round(self.goal_fraction, 6), "goal_radius": self.goal_radius,
                "converged_fraction": round(self.converged_fraction, 6),
                "fractions": {str(k): round(v, 6) for k, v in self.fractions.items()},
                **dict(self.stats)}


def goal_radius(scenario, goal) -> float:
    """How close counts as reaching ``goal``: a fire's extinguishing range, the dock's
    radius, else 1e-3."""
    for f in scenario.fires:
        if tuple(map(float, f.center)) == tuple(goal):
            return float(f.radius)
    if tuple(map(float, scenario.dock.center)) == tuple(goal):
        return float(scenario.dock.radius)
    return 1e-3


def is_goal_like(cp, goal: np.ndarray, radius: float) -> bool:
    """A local minimum (or ring of minima) within ``radius`` of the goal: the state a robot
    sent to the goal settles in when it succeeds."""
    if cp.ring is not None:
        return (cp.ring.radial_type == "minimum"
                and float(np.hypot(*(np.asarray(cp.ring.center) - goal))) + cp.ring.radius
                <= radius)
    return cp.type == "minimum" and float(np.hypot(*(np.asarray(cp.point) - goal))) <= radius


#: Piece of the saddle check's horizon integrated between two checks for arrival at a minimum.
SADDLE_CHECK_CHUNK = 20.0


def _stable(cp) -> bool:
    """A minimum or a ring of minima: the only places an arrival is accepted early."""
    if cp.ring is not None:
        return cp.ring.radial_type == "minimum"
    return cp.type == "minimum"


def _continue_flow(f, q: np.ndarray, g: np.ndarray, cps, tol: float, horizon: float
                   ) -> np.ndarray:
    """End points of the continuous flow from each row of ``q``: integrated in pieces of
    ``SADDLE_CHECK_CHUNK`` until it rests near a minimum or ``horizon`` is used."""
    from scipy.integrate import solve_ivp

    def rhs(_t, y):
        grad = f.gradient(y.reshape(1, 2), g)[0]
        return np.where(np.isfinite(grad), -grad, 0.0)

    out = q.copy()
    for k in range(len(q)):
        t = 0.0
        while t < horizon:
            sol = solve_ivp(rhs, (0.0, SADDLE_CHECK_CHUNK), out[k], method="LSODA",
                            rtol=1e-8, atol=1e-10)
            moved = float(np.hypot(*(sol.y[:, -1] - out[k])))
            out[k] = sol.y[:, -1]
            t += SADDLE_CHECK_CHUNK
            lab = int(_label(out[k:k + 1], cps, tol)[0])
            if lab >= 0 and ((_stable(cps[lab]) and moved < tol) or moved < 1e-12):
                # At a minimum, or at rest on a saddle's stable manifold (to rounding).
                break
    return out


def _label(points: np.ndarray, cps, tol: float) -> np.ndarray:
    labels = np.full(len(points), -1, dtype=int)
    best = np.full(len(points), np.inf)
    for i, cp in enumerate(cps):
        if cp.ring is not None:
            d = np.abs(np.hypot(points[:, 0] - cp.ring.center[0],
                                points[:, 1] - cp.ring.center[1]) - cp.ring.radius)
        else:
            d = np.hypot(points[:, 0] - cp.point[0], points[:, 1] - cp.point[1])
        hit = (d < tol) & (d < best)
        labels[hit] = i
        best[hit] = d[hit]
    return labels


def basins(scenario, goal, *, n: int = 41, dt: float | None = None, discrete: bool = False,
           parked: Sequence[Sequence[float]] = (), report=None, max_steps: int | None = None,
           tol: float | None = None, saddle_check_horizon: float = 400.0) -> BasinMap:
    """Run every free start of an ``n x n`` grid and label where it ends.

    Parameters
    ----------
    scenario, goal
        As for :func:`~apfcheck.equilibria.find_critical_points`.
    n
        Grid size per axis.
    dt
        Step of the discrete update (default ``scenario.sim.dt``); ignored for the flow.
    discrete
        False: gradient flow. True: ``q + dt * sat(-grad U, robots.max_speed)``.
    report
        A precomputed :class:`EquilibriumReport` for this goal (computed when None).
    max_steps
        Step budget (default: ``sim.steps`` for the discrete update, 4000 for the flow).
    tol
        Distance to a critical point that counts as arrival (default 1e-3 for the flow,
        ``max(1e-3, 2 * max_speed * dt)`` for the discrete update).
    saddle_check_horizon
        Flow time over which a start of the gradient flow that stopped near a saddle or a
        maximum is continued (``Settings.saddle_check_horizon``; the default is the ``quick``
        profile's).

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> bm = basins(load_scenario("paper"), (0.9, -0.9), n=9)
    >>> 0.9 < bm.goal_fraction <= 1.0
    True
    """
    if not isinstance(n, int) or isinstance(n, bool) or n < 2:
        raise InvalidArgument(f"n must be an int >= 2, got n={n!r}")
    from apfcheck.equilibria.certify import check_goal, find_critical_points, interval_model

    goal = check_goal(goal)
    dt = _checked_dt(scenario, dt)
    _check_horizon(saddle_check_horizon)
    if report is None:
        report = find_critical_points(scenario, goal, parked=parked, revalidate=False)
    cps = report.critical_points
    f = interval_model(scenario, parked=parked).model.numpy
    xmin, xmax, ymin, ymax = scenario.arena.bounds
    x = np.linspace(xmin, xmax, n)
    y = np.linspace(ymin, ymax, n)
    grid = np.stack(np.meshgrid(x, y), axis=-1).reshape(-1, 2)
    free = free_mask(scenario, grid)
    g = np.asarray(goal)
    q = grid[free].copy()
    max_speed = float(scenario.robots.max_speed)
    steps, tol = _budget(scenario, discrete, max_steps, tol, max_speed, dt)
    update = _Update(discrete, dt, max_speed)
    done_at = _descend(f, q, g, cps, tol, steps, update)
    labels_free = _label(q, cps, tol)
    rechecked = 0
    if not discrete:
        labels_free, rechecked = _continue_saddle_ends(f, q, g, cps, tol, labels_free,
                                                       saddle_check_horizon)
    labels = np.full(len(grid), -1, dtype=int)
    labels[free] = labels_free
    final = np.full((len(grid), 2), np.nan)
    final[free] = q
    rg = goal_radius(scenario, goal)
    goal_labels = [i for i, cp in enumerate(cps) if is_goal_like(cp, g, rg)]
    n_free = int(free.sum())
    goal_fraction, converged, fractions = _shares(labels_free, len(cps), goal_labels, n_free)
    within = np.hypot(q[:, 0] - g[0], q[:, 1] - g[1]) <= rg
    stats = {"tol": tol, "goal_labels": goal_labels,
             "within_goal_radius_fraction": float(within.sum() / n_free) if n_free else 0.0,
             "steps_used": int(done_at.max()) if len(done_at) else 0,
             "not_converged": int((labels_free < 0).sum()),
             "saddle_ends_continued_by_solve_ivp": rechecked,
             "goal_fraction_means": _goal_meaning(scenario, g, [cps[i] for i in goal_labels])}
    return BasinMap(goal, x, y, labels.reshape(n, n), free.reshape(n, n),
                    final.reshape(n, n, 2), cps, goal_fraction, rg, converged, fractions,
                    discrete, dt if discrete else None, steps, stats)


def _check_horizon(saddle_check_horizon) -> None:
    if (isinstance(saddle_check_horizon, bool) or not isinstance(saddle_check_horizon, int | float)
            or not 0 < saddle_check_horizon < math.inf):
        raise InvalidArgument(f"saddle_check_horizon must be a positive finite number, got "
                              f"saddle_check_horizon={saddle_check_horizon!r}")


def _budget(scenario, discrete: bool, max_steps, tol, max_speed: float, dt: float
            ) -> tuple[int, float]:
    """The step budget and the arrival distance, defaulted for the update rule."""
    if discrete:
        steps = int(scenario.sim.steps if max_steps is None else max_steps)
        return steps, max(1e-3, 2 * max_speed * dt) if tol is None else tol
    return 4000 if max_steps is None else int(max_steps), 1e-3 if tol is None else tol


def _shares(labels: np.ndarray, n_cps: int, goal_labels, n_free: int
            ) -> tuple[float, float, dict[int, float]]:
    """The fractions of the ``n_free`` starts that reach a goal-like critical point, that
    reach any, and that reach each."""
    if not n_free:
        return 0.0, 0.0, {}
    return (float(np.isin(labels, goal_labels).sum() / n_free),
            float((labels >= 0).sum() / n_free),
            {i: float((labels == i).sum() / n_free) for i in range(n_cps)})


def _checked_dt(scenario, dt) -> float:
    """``dt``, or the scenario's ``sim.dt`` when None; refused unless positive."""
    if dt is None:
        dt = float(scenario.sim.dt)
    if not (isinstance(dt, int | float) and dt > 0):
        raise InvalidArgument(f"dt must be positive, got dt={dt!r}")
    return dt


@dataclass(frozen=True)
class _Update:
    """The update rule: the simulator's speed-capped step of ``dt`` (``discrete``), or an
    Euler step of the gradient flow."""

    discrete: bool
    dt: float
    max_speed: float

    def step(self, f, qa: np.ndarray, g: np.ndarray) -> np.ndarray:
        """The displacement of each row of ``qa`` in one step."""
        grad = f.gradient(qa, g)
        grad = np.where(np.isfinite(grad), grad, 0.0)
        if self.discrete:
            force = -grad
            norm = np.linalg.norm(force, axis=1)
            scale = np.where(norm > self.max_speed,
                             self.max_speed / np.maximum(norm, 1e-300), 1.0)
            return self.dt * force * scale[:, None]
        # Euler step min(h0, 0.9 / |H|), stable for the local curvature, capped in length.
        h = f.hessian(qa, g)
        hn = np.sqrt(np.nan_to_num(np.sum(h * h, axis=(1, 2)), posinf=1e300))
        hstep = np.minimum(0.25, 0.9 / np.maximum(hn, 1e-12))
        step = -grad * hstep[:, None]
        length = np.linalg.norm(step, axis=1)
        step *= np.where(length > 0.02, 0.02 / np.maximum(length, 1e-300), 1.0)[:, None]
        return step


def _descend(f, q: np.ndarray, g: np.ndarray, cps, tol: float, steps: int, update: _Update
             ) -> np.ndarray:
    """Move every row of ``q`` (in place) by ``update`` until it arrives at a critical point
    or ``steps`` are used; returns the step count at arrival (-1 for none) of each row.

    Arrival is checked every 20 steps: near a critical point, and (discrete update, which may
    chatter by one step) not drifting since the last check. For the flow a stop near a saddle
    is provisional: :func:`_continue_saddle_ends` decides it."""
    active = np.ones(len(q), dtype=bool)
    previous = q.copy()
    done_at = np.full(len(q), -1)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        for k in range(steps):
            idx = np.nonzero(active)[0]
            if len(idx) == 0:
                break
            qa = q[idx]
            q[idx] = qa + update.step(f, qa, g)
            if k % 20 == 19:
                lab = _label(q[idx], cps, tol)
                drift = np.linalg.norm(q[idx] - previous[idx], axis=1)
                arrived = (lab >= 0) & (drift < 0.5 * tol)
                active[idx[arrived]] = False
                done_at[idx[arrived]] = k + 1
                previous[idx] = q[idx]
    return done_at


def _continue_saddle_ends(f, q: np.ndarray, g: np.ndarray, cps, tol: float,
                          labels: np.ndarray, horizon: float) -> tuple[np.ndarray, int]:
    """Continue (in place) the flow from every row of ``q`` labelled with a saddle or a
    maximum over ``horizon``; returns the new labels and how many rows were continued."""
    stable = np.array([_stable(cp) for cp in cps] + [False])  # [-1] = no label
    near_saddle = np.flatnonzero((labels >= 0) & ~stable[labels])
    if not len(near_saddle):
        return labels, 0
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        q[near_saddle] = _continue_flow(f, q[near_saddle], g, cps, tol, horizon)
    return _label(q, cps, tol), len(near_saddle)


def _goal_meaning(scenario, g: np.ndarray, goal_cps) -> str:
    """What ``goal_fraction`` counts, in words (the goal may be a pole of U)."""
    rings = [cp.ring.radius for cp in goal_cps if cp.ring is not None]
    if rings:
        return (f"arrival on the ring of minima of radius {min(rings):.6g} around the goal; "
                "the goal itself is a pole of U (it repels) and no trajectory reaches it")
    return "arrival at a minimum within the goal radius"
