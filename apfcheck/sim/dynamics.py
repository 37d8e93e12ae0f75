"""Reference (numpy) forms of the motion models, for tests and for users.

The kernels in :mod:`apfcheck.sim.kernels` integrate the same models inside the compiled loop;
these vectorised functions state them once more in array form so that the property tests can
check the kernels against an independent formulation.  Nothing here is on the hot path.
"""

from __future__ import annotations

import numpy as np

__all__ = ["control_points", "si_to_unicycle", "unicycle_point_velocity"]


def control_points(positions, headings, *, projection_distance: float) -> np.ndarray:
    """Projection points ``p = x + l (cos th, sin th)``, shape like ``positions`` (..., 2).

    Examples
    --------
    >>> control_points([[0.0, 0.0]], [0.0], projection_distance=0.05).tolist()
    [[0.05, 0.0]]
    """
    x = np.asarray(positions, dtype=float)
    th = np.asarray(headings, dtype=float)
    return x + projection_distance * np.stack([np.cos(th), np.sin(th)], axis=-1)


def si_to_unicycle(u, headings, *, projection_distance: float, max_angular_speed: float = np.inf
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Robotarium's mapping of a point velocity ``u`` (..., 2) to ``(v, w)``.

    ``v = cos th u_x + sin th u_y`` and ``w = (-sin th u_x + cos th u_y) / l``, with ``|w|``
    clipped to ``max_angular_speed``.

    Examples
    --------
    >>> v, w = si_to_unicycle([[0.0, 0.1]], [0.0], projection_distance=0.05)
    >>> float(v[0]), float(w[0])
    (0.0, 2.0)
    """
    u = np.asarray(u, dtype=float)
    th = np.asarray(headings, dtype=float)
    c, s = np.cos(th), np.sin(th)
    v = c * u[..., 0] + s * u[..., 1]
    w = (-s * u[..., 0] + c * u[..., 1]) / projection_distance
    return v, np.clip(w, -max_angular_speed, max_angular_speed)


def unicycle_point_velocity(v, w, headings, *, projection_distance: float) -> np.ndarray:
    """Velocity of the projection point for unicycle inputs ``(v, w)``: the inverse map.

    Examples
    --------
    >>> unicycle_point_velocity([0.0], [2.0], [0.0], projection_distance=0.05).tolist()
    [[0.0, 0.1]]
    """
    v = np.asarray(v, dtype=float)
    w = np.asarray(w, dtype=float)
    th = np.asarray(headings, dtype=float)
    c, s = np.cos(th), np.sin(th)
    lw = projection_distance * w
    return np.stack([v * c - lw * s, v * s + lw * c], axis=-1)
