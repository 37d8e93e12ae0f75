"""A minimal filtered closed loop with explicit goals, for the CBF claims and tests.

This module owns a small, documented loop: robots pursue given goals with a saturated
proportional law, the safety filter corrects the velocity, and the robots move as Euler-sampled
single integrators or as Robotarium unicycles (projection point ahead of the axle, |w| clipped,
wheel speeds capped *after* the filter, as the Robotarium does).  It exists because the CBF
claims need scenes the firefighting controller of :mod:`apfcheck.sim` does not produce
(head-on swaps, chosen goals); preset episodes are simulated with :func:`apfcheck.sim.simulate`.
It has no battery, fires or allocation.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from apfcheck.cbf.barriers import all_pairs
from apfcheck.cbf.filter import (
    checked_array,
    checked_choice,
    checked_positive,
    clip_norm,
    safety_filter,
)
from apfcheck.errors import InvalidArgument
from apfcheck.numerics import row_norms

__all__ = ["ClosedLoopResult", "closed_loop", "unicycle_step"]


@dataclass(frozen=True)
class ClosedLoopResult:
    """Traces of one filtered closed-loop run (``T`` steps, ``N`` robots).

    Parameters
    ----------
    points
        ``(T+1, N, 2)`` controlled points: robot positions (single integrator) or projection
        points (unicycle); the filter acts on these.
    headings
        ``(T+1, N)`` headings for the unicycle, None for single integrators.
    inputs
        ``(T, N, 2)`` filtered velocities the filter returned.
    applied
        ``(T, N, 2)`` velocities of the controlled points over each step: the filtered ones for
        single integrators; for unicycles the displacement over the step divided by ``dt``
        (after the angular clip and the wheel cap).
    barrier
        ``(T+1,)`` minimum over pairs of ``||p_i - p_j||^2 - d_min^2`` on ``points``.
    statuses
        Filter status of each step.
    goal_distance
        ``(T+1, N)`` distance of each controlled point to its goal.
    """

    points: np.ndarray
    headings: np.ndarray | None
    inputs: np.ndarray
    applied: np.ndarray
    barrier: np.ndarray
    statuses: tuple[str, ...]
    goal_distance: np.ndarray

    def __post_init__(self) -> None:
        for name in ("points", "headings", "inputs", "applied", "barrier", "goal_distance"):
            a = getattr(self, name)
            if a is not None:
                a.flags.writeable = False

    @property
    def fallbacks(self) -> int:
        """Number of steps where the filter stopped the robots."""
        return sum(s == "fallback" for s in self.statuses)


def unicycle_step(axle: np.ndarray, headings: np.ndarray, u: np.ndarray, *, dt: float,
                  projection_distance: float = 0.05, max_angular_speed: float = math.pi,
                  max_wheel_speed: float = 12.5, wheel_radius: float = 0.016,
                  base_length: float = 0.105) -> tuple[np.ndarray, np.ndarray]:
    """One Robotarium step: point velocity ``u`` -> (v, w) -> |w| clip -> wheel cap -> Euler.

    Parameters
    ----------
    axle
        ``(N, 2)`` axle centres.
    headings
        ``(N,)`` headings.
    u
        ``(N, 2)`` desired velocities of the projection points.

    Returns
    -------
    axle, headings
        After one Euler step of ``dt``.

    Examples
    --------
    >>> a, th = unicycle_step(np.zeros((1, 2)), np.zeros(1), np.array([[0.1, 0.0]]), dt=0.5)
    >>> bool(np.allclose(a, [[0.05, 0.0]])), bool(np.allclose(th, [0.0]))
    (True, True)
    """
    c, s = np.cos(headings), np.sin(headings)
    v = c * u[:, 0] + s * u[:, 1]
    w = np.clip((-s * u[:, 0] + c * u[:, 1]) / projection_distance,
                -max_angular_speed, max_angular_speed)
    # Each wheel is clipped on its own, as the Robotarium does; this can turn the robot.
    left = np.clip((2 * v - base_length * w) / (2 * wheel_radius), -max_wheel_speed,
                   max_wheel_speed)
    right = np.clip((2 * v + base_length * w) / (2 * wheel_radius), -max_wheel_speed,
                    max_wheel_speed)
    v = wheel_radius * (left + right) / 2
    w = wheel_radius * (right - left) / base_length
    new_axle = axle + dt * np.stack([v * c, v * s], axis=1)
    return new_axle, headings + dt * w


def _barrier_min(points: np.ndarray, d_min: float) -> float:
    i, j = all_pairs(points.shape[0])
    if not len(i):
        return math.inf
    d = points[i] - points[j]
    return float(np.min(d[:, 0] ** 2 + d[:, 1] ** 2) - d_min * d_min)


def closed_loop(start: object, goals: object, *, steps: int, dt: float, d_min: float,
                alpha: float | None = None, form: str = "linear",
                variant: str = "centralised", max_speed: float | None = None,
                k_att: float = 1.0, nominal_limit: float | None = None,
                obstacles: object = None, bounds: object = None,
                dynamics: str = "single_integrator", headings: object = None,
                projection_distance: float = 0.05, max_angular_speed: float = math.pi,
                max_wheel_speed: float = 12.5, wheel_radius: float = 0.016,
                base_length: float = 0.105,
                nominal: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
                ) -> ClosedLoopResult:
    """Run ``steps`` filtered steps from ``start`` toward ``goals``.

    The nominal input is ``-k_att (p - goal)`` (or ``nominal(p, goals)``), scaled to norm
    ``nominal_limit`` when larger; it is filtered by :func:`~apfcheck.cbf.safety_filter` with
    ``d_min``, ``alpha``, ``form``, ``variant``, ``max_speed``, ``obstacles`` and ``bounds``.

    Parameters
    ----------
    start, goals
        ``(N, 2)`` initial controlled points and goals.
    steps, dt
        Number of Euler steps and their length.
    dynamics
        ``"single_integrator"`` (``p += dt u``) or ``"unicycle"`` (:func:`unicycle_step`).
    headings
        ``(N,)`` initial headings for the unicycle (default: facing the goal).
    nominal
        ``nominal(points, goals) -> (N, 2)``: the nominal input before the ``nominal_limit``
        scaling, e.g. a scenario's APF force (``k_att`` is then unused); None: the
        proportional law.

    Examples
    --------
    >>> r = closed_loop([[-0.5, 0.0], [0.5, 0.0]], [[0.5, 0.0], [-0.5, 0.0]], steps=40,
    ...                 dt=0.1, d_min=0.2, alpha=1.0)
    >>> bool(r.barrier.min() >= 0), r.points.shape
    (True, (41, 2, 2))
    """
    p = checked_array("start", start, (None, 2))
    n = p.shape[0]
    g = checked_array("goals", goals, (n, 2))
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise InvalidArgument(f"steps must be a positive int, got steps={steps!r}")
    dt = checked_positive("dt", dt)
    k_att = checked_positive("k_att", k_att)
    if nominal_limit is not None:
        nominal_limit = checked_positive("nominal_limit", nominal_limit)
    dynamics = checked_choice("dynamics", dynamics, ("single_integrator", "unicycle"))
    if nominal is not None and not callable(nominal):
        raise InvalidArgument(f"nominal must be callable or None, got nominal={nominal!r}")
    th = None
    axle = None
    if dynamics == "unicycle":
        if headings is None:
            delta = g - p
            th = np.arctan2(delta[:, 1], delta[:, 0])
        else:
            th = checked_array("headings", headings, (n,))
        axle = p - projection_distance * np.stack([np.cos(th), np.sin(th)], axis=1)
    pts = np.empty((steps + 1, n, 2))
    hds = np.empty((steps + 1, n)) if th is not None else None
    inputs = np.empty((steps, n, 2))
    applied = np.empty((steps, n, 2))
    barrier = np.empty(steps + 1)
    statuses: list[str] = []
    pts[0] = p
    barrier[0] = _barrier_min(p, d_min)
    if hds is not None:
        hds[0] = th
    for k in range(steps):
        u_nom = -k_att * (p - g) if nominal is None else np.array(nominal(p, g), dtype=float)
        if nominal_limit is not None:
            u_nom = clip_norm(u_nom, nominal_limit)
        res = safety_filter(p, u_nom, d_min=d_min, alpha=alpha, form=form, variant=variant,
                            max_speed=max_speed, obstacles=obstacles, bounds=bounds)
        statuses.append(res.status)
        inputs[k] = res.u
        if dynamics == "single_integrator":
            p_next = p + dt * res.u
        else:
            axle, th = unicycle_step(axle, th, res.u, dt=dt,
                                     projection_distance=projection_distance,
                                     max_angular_speed=max_angular_speed,
                                     max_wheel_speed=max_wheel_speed,
                                     wheel_radius=wheel_radius, base_length=base_length)
            p_next = axle + projection_distance * np.stack([np.cos(th), np.sin(th)], axis=1)
            hds[k + 1] = th
        applied[k] = (p_next - p) / dt
        p = p_next
        pts[k + 1] = p
        barrier[k + 1] = _barrier_min(p, d_min)
    dist = row_norms(pts - g[None])
    return ClosedLoopResult(pts, hds, inputs, applied, barrier, tuple(statuses), dist)
