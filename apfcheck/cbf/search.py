"""Counterexample searches for the CBF claims, and an independent reference filter.

This module owns the searches (sampled-data invariance violations of the unicycle loop, and
Hypothesis-driven deadlock search) and :func:`reference_filter`, a second, independent solve of
the filter QP with SciPy's SLSQP used to re-check witnesses and in tests.  It decides no
verdict; ``proofs/claim_s2_6_cbf.py`` does.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import mpmath
import numpy as np
from scipy.optimize import minimize

from apfcheck.cbf.closed_loop import closed_loop
from apfcheck.errors import InvalidArgument
from apfcheck.numerics import row_norms

__all__ = ["Deadlock", "Violation", "find_deadlock", "find_invariance_violation",
           "mp_unicycle_barrier", "reference_filter"]


def reference_filter(points: np.ndarray, u_nominal: np.ndarray, *, d_min: float,
                     alpha: float, form: str = "linear",
                     max_speed: float | None = None) -> np.ndarray:
    """The centralised pairwise filter QP solved by SLSQP (no Clarabel, no apfcheck.cbf code).

    ``form="robotarium"`` clips the nominal input to norm 0.2 and uses ``alpha h^3``.  Only
    robot-robot rows (and the speed bound) are modelled: enough for the witnesses here.

    Examples
    --------
    >>> u = reference_filter(np.array([[0.0, 0.0], [0.2, 0.0]]),
    ...                      np.array([[1.0, 0.0], [-1.0, 0.0]]), d_min=0.1, alpha=1.0)
    >>> bool(np.allclose(u, [[0.0375, 0.0], [-0.0375, 0.0]], atol=1e-8))
    True
    """
    n = points.shape[0]
    u_nom = np.array(u_nominal, dtype=float)
    if form == "robotarium":
        norms = row_norms(u_nom)
        big = norms > 0.2
        u_nom[big] *= (0.2 / norms[big])[:, None]
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    rows = np.zeros((len(pairs), 2 * n))
    rhs = np.zeros(len(pairs))
    for k, (i, j) in enumerate(pairs):
        d = points[i] - points[j]
        h = float(d @ d - d_min ** 2)
        rows[k, 2 * i:2 * i + 2] = 2 * d
        rows[k, 2 * j:2 * j + 2] = -2 * d
        rhs[k] = alpha * h if form == "linear" else alpha * h ** 3
    cons = [{"type": "ineq", "fun": lambda x: rows @ x + rhs, "jac": lambda x: rows}]
    if max_speed is not None:
        def speed(x: np.ndarray) -> np.ndarray:
            return max_speed ** 2 - (x.reshape(-1, 2) ** 2).sum(axis=1)

        def speed_jac(x: np.ndarray) -> np.ndarray:
            jac = np.zeros((n, 2 * n))
            for i in range(n):
                jac[i, 2 * i:2 * i + 2] = -2 * x[2 * i:2 * i + 2]
            return jac

        cons.append({"type": "ineq", "fun": speed, "jac": speed_jac})
    target = u_nom.reshape(-1)
    res = minimize(lambda x: float(((x - target) ** 2).sum()), np.zeros(2 * n),
                   jac=lambda x: 2 * (x - target), constraints=cons, method="SLSQP",
                   options={"ftol": 1e-15, "maxiter": 500})
    return res.x.reshape(n, 2)


def mp_unicycle_barrier(axle: np.ndarray, headings: np.ndarray, u: np.ndarray, *, dt: float,
                        d_min: float, projection_distance: float, max_angular_speed: float,
                        max_wheel_speed: float, wheel_radius: float, base_length: float,
                        dps: int = 40) -> tuple[mpmath.mpf, mpmath.mpf]:
    """``(min h before, min h after)`` one Robotarium unicycle step, in mpmath at ``dps`` digits.

    An independent re-implementation of the step (mapping, |w| clip, per-wheel cap, Euler) used
    to re-check witnesses; it shares no code with :func:`apfcheck.cbf.closed_loop.unicycle_step`.
    """
    with mpmath.workdps(dps):
        mp = mpmath.mpf
        l_proj, cap = mp(projection_distance), mp(max_wheel_speed)
        rad, base, step = mp(wheel_radius), mp(base_length), mp(dt)
        before, after = [], []
        for k in range(axle.shape[0]):
            th = mp(headings[k])
            x, y = mp(axle[k][0]), mp(axle[k][1])
            ux, uy = mp(u[k][0]), mp(u[k][1])
            c, s = mpmath.cos(th), mpmath.sin(th)
            v = c * ux + s * uy
            w = (-s * ux + c * uy) / l_proj
            w = max(-mp(max_angular_speed), min(mp(max_angular_speed), w))
            left = max(-cap, min(cap, (2 * v - base * w) / (2 * rad)))
            right = max(-cap, min(cap, (2 * v + base * w) / (2 * rad)))
            v, w = rad * (left + right) / 2, rad * (right - left) / base
            before.append((x + l_proj * c, y + l_proj * s))
            x2, y2, th2 = x + step * v * c, y + step * v * s, th + step * w
            after.append((x2 + l_proj * mpmath.cos(th2), y2 + l_proj * mpmath.sin(th2)))

        def hmin(pts: list) -> mpmath.mpf:
            return min((pts[i][0] - pts[j][0]) ** 2 + (pts[i][1] - pts[j][1]) ** 2
                       - mp(d_min) ** 2 for i in range(len(pts)) for j in range(i + 1, len(pts)))

        return hmin(before), hmin(after)


@dataclass(frozen=True)
class Violation:
    """A step of a filtered unicycle loop where ``h_k >= 0`` but ``h_{k+1} < 0``.

    ``axle`` (N, 2), ``headings`` (N,), ``u`` (N, 2) filtered input and ``u_nominal`` (N, 2)
    at step ``step`` of episode ``episode``; ``h_before``/``h_after`` as float.
    """

    episode: int
    step: int
    axle: np.ndarray
    headings: np.ndarray
    u: np.ndarray
    u_nominal: np.ndarray
    h_before: float
    h_after: float


def find_invariance_violation(*, n_robots: int, episodes: int, steps: int, dt: float,
                              d_min: float, alpha: float | None, form: str,
                              nominal_limit: float, k_att: float, seed: int,
                              projection_distance: float = 0.05,
                              max_angular_speed: float = math.pi,
                              max_wheel_speed: float = 12.5, wheel_radius: float = 0.016,
                              base_length: float = 0.105,
                              max_speed: float | None = None) -> tuple[Violation | None, float]:
    """Seeded random search: unicycle loops started just outside contact with random headings.

    Each episode places 2..``n_robots`` robots in a 0.8 x 0.8 box with every pair farther than
    ``1.01 d_min``, random headings and random goals, and runs :func:`closed_loop` with the
    unicycle mapping and wheel cap.  Returns the first violation (or None) and the smallest
    barrier value seen.
    """
    if episodes < 1 or n_robots < 2:
        raise InvalidArgument(f"need episodes >= 1 and n_robots >= 2, got episodes={episodes}, "
                              f"n_robots={n_robots}")
    rng = np.random.default_rng(seed)
    worst = math.inf
    for e in range(episodes):
        n = int(rng.integers(2, n_robots + 1))
        while True:
            start = rng.uniform(-0.4, 0.4, (n, 2))
            gaps = np.linalg.norm(start[:, None] - start[None], axis=2) + 10 * np.eye(n)
            if gaps.min() > 1.01 * d_min:
                break
        goals = rng.uniform(-0.8, 0.8, (n, 2))
        headings = rng.uniform(-math.pi, math.pi, n)
        r = closed_loop(start, goals, steps=steps, dt=dt, d_min=d_min, alpha=alpha, form=form,
                        max_speed=max_speed, k_att=k_att, nominal_limit=nominal_limit,
                        dynamics="unicycle", headings=headings,
                        projection_distance=projection_distance,
                        max_angular_speed=max_angular_speed, max_wheel_speed=max_wheel_speed,
                        wheel_radius=wheel_radius, base_length=base_length)
        worst = min(worst, float(r.barrier.min()))
        bad = np.flatnonzero((r.barrier[:-1] >= 0) & (r.barrier[1:] < 0))
        if len(bad):
            k = int(bad[0])
            th = r.headings[k]
            axle = r.points[k] - projection_distance * np.stack([np.cos(th), np.sin(th)], 1)
            u_nom = -k_att * (r.points[k] - goals)
            norms = row_norms(u_nom)
            big = norms > nominal_limit
            u_nom[big] *= (nominal_limit / norms[big])[:, None]
            return Violation(e, k, axle, th.copy(), r.inputs[k].copy(), u_nom,
                             float(r.barrier[k]), float(r.barrier[k + 1])), worst
    return None, worst


@dataclass(frozen=True)
class Deadlock:
    """A scene whose filtered single-integrator loop stalls away from the goals.

    ``start``/``goals`` (N, 2); over the last ``window`` of ``steps`` steps every robot moved
    slower than ``speed_tol``, yet the farthest robot ended ``goal_gap`` from its goal.
    ``examples`` is how many scenes Hypothesis tried.
    """

    start: np.ndarray
    goals: np.ndarray
    final: np.ndarray
    steps: int
    window: int
    max_recent_speed: float
    goal_gap: float
    min_barrier: float
    examples: int


def stalled(points: np.ndarray, goals: np.ndarray, *, dt: float, window: int,
            speed_tol: float, goal_tol: float) -> tuple[bool, float, float]:
    """Whether a ``(T+1, N, 2)`` trace ends stalled away from ``goals``; speed and gap too."""
    recent = row_norms(np.diff(points[-window - 1:], axis=0)).max() / dt
    gap = float(row_norms(points[-1] - goals).max())
    return bool(recent < speed_tol and gap > goal_tol), float(recent), gap


def find_deadlock(*, max_robots: int, dt: float, d_min: float, alpha: float | None,
                  form: str, max_speed: float | None, nominal_limit: float,
                  k_att: float, max_examples: int, seed: int,
                  variant: str = "centralised", center: tuple[float, float] = (0.0, 0.0),
                  admissible: Callable[[np.ndarray], bool] | None = None,
                  **loop: Any) -> tuple[Deadlock | None, int]:
    """Hypothesis search (``find``, derandomised from ``seed``) for a stalled filtered loop.

    Scenes: ``n`` robots (2..``max_robots``) on a circle of radius ``R`` around ``center`` at
    angles ``2 pi k / n + jitter_k``, each sent to the antipodal point, so that the simplest
    examples Hypothesis shrinks toward are the symmetric swaps.  A scene stalls when over the
    last 20 steps no robot moves faster than 1e-2 * ``nominal_limit`` while some robot is more
    than ``d_min`` from its goal.  Returns the deadlock (or None) and the examples tried.
    ``admissible(points)`` (if given) rejects scenes whose starts or goals it refuses (e.g.
    inside a tree).  ``loop`` goes to :func:`~apfcheck.cbf.closed_loop.closed_loop` as it is
    (``nominal``, ``obstacles``, ``dynamics`` and the unicycle parameters).
    """
    from hypothesis import HealthCheck, Phase, find, settings
    from hypothesis import strategies as st
    from hypothesis.errors import NoSuchExample

    window = 20
    speed_tol = 1e-2 * nominal_limit
    tried = [0]
    cache: dict[tuple, tuple] = {}

    def scene(data: tuple) -> tuple[np.ndarray, np.ndarray]:
        n, radius, jitter = data
        ang = 2 * math.pi * np.arange(n) / n + np.asarray(jitter[:n])
        ray = radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        return np.asarray(center) + ray, np.asarray(center) - ray

    def run(data: tuple):
        key = (data[0], data[1], tuple(data[2]))
        if key not in cache:
            start, goals = scene(data)
            travel = 2 * data[1] / (nominal_limit * dt)
            steps = int(min(3 * travel + window, 4000))
            r = closed_loop(start, goals, steps=steps, dt=dt, d_min=d_min, alpha=alpha,
                            form=form, variant=variant, max_speed=max_speed, k_att=k_att,
                            nominal_limit=nominal_limit, **loop)
            cache[key] = (r, steps)
        return cache[key]

    def is_deadlock(data: tuple) -> bool:
        tried[0] += 1
        start, goals = scene(data)
        gaps = np.linalg.norm(start[:, None] - start[None], axis=2) + 10 * np.eye(len(start))
        if gaps.min() <= 1.05 * d_min:
            return False
        if admissible is not None and not (admissible(start) and admissible(goals)):
            return False
        r, _ = run(data)
        ok, _, _ = stalled(r.points, goals, dt=dt, window=window, speed_tol=speed_tol,
                           goal_tol=d_min)
        return ok

    strategy = st.tuples(
        st.integers(2, max_robots),
        st.floats(max(0.3, 2 * d_min), 0.8),
        st.lists(st.floats(-0.3, 0.3), min_size=max_robots, max_size=max_robots))
    cfg = settings(max_examples=max_examples, derandomize=True, database=None,
                   deadline=None, phases=[Phase.generate, Phase.shrink],
                   suppress_health_check=list(HealthCheck))
    try:
        found = find(strategy, is_deadlock, settings=cfg, random=None)
    except NoSuchExample:
        return None, tried[0]
    start, goals = scene(found)
    r, steps = run(found)
    _, speed, gap = stalled(r.points, goals, dt=dt, window=window, speed_tol=speed_tol,
                            goal_tol=d_min)
    return Deadlock(start, goals, r.points[-1].copy(), steps, window, speed, gap,
                    float(r.barrier.min()), tried[0]), tried[0]
