"""Task allocation rules: which fire each robot fights.

``fixed-order`` (the published script) is evaluated inside the kernels: every robot that is not
low targets the first fire still burning.  ``nearest-energy`` (the paper's §1.8 and §2.4.1,
which give no formula) is defined here and solved with the Hungarian method.  This module must
not move robots.

The documented ``nearest-energy`` cost of robot ``i`` for fire ``f`` is

    c_if = ||p_i - f|| * recharge_to / battery_i,

distance weighted by the inverse state of charge, so a closer robot with more energy wins a
fire ("robots with higher energy levels and closer proximity are prioritized", §2.4.1).  Each
burning fire is offered ``ceil(n_available / n_burning)`` times, so the team splits evenly, and a
minimum-cost assignment is taken.  Robots that are low or depleted get ``-1`` (they go to the
dock).  The assignment is recomputed only when the set of available robots or burning fires
changes ("dynamic reallocation", §2.4.1), which keeps it from chattering between steps.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import linear_sum_assignment

from apfcheck.errors import InvalidArgument

__all__ = ["nearest_energy_assignment"]


def nearest_energy_assignment(points, battery, fire_centers, burning, *, low_threshold: float,
                              recharge_to: float) -> np.ndarray:
    """Minimum-cost assignment of available robots to burning fires.

    Parameters
    ----------
    points
        Robot control points, shape (N, 2).
    battery
        Battery levels, shape (N,).
    fire_centers
        Fire centres, shape (F, 2).
    burning
        Which fires still burn, shape (F,), bool.
    low_threshold, recharge_to
        The scenario's energy thresholds.

    Returns
    -------
    numpy.ndarray
        Fire index per robot, shape (N,), ``-1`` for an unassigned robot.

    Examples
    --------
    >>> nearest_energy_assignment([[0, 0], [1, 0]], [90, 90], [[0.9, 0], [0.1, 0]],
    ...                           [True, True], low_threshold=25, recharge_to=100).tolist()
    [1, 0]
    """
    p = np.asarray(points, dtype=float)
    e = np.asarray(battery, dtype=float)
    c = np.asarray(fire_centers, dtype=float).reshape(-1, 2)
    burn = np.asarray(burning, dtype=bool)
    if p.ndim != 2 or p.shape[1] != 2 or e.shape != (p.shape[0],) or burn.shape != (len(c),):
        raise InvalidArgument(f"expected points (N, 2), battery (N,), burning (F,), got "
                              f"{p.shape}, {e.shape}, {burn.shape} for F={len(c)}")
    out = np.full(p.shape[0], -1, dtype=np.int64)
    avail = np.flatnonzero((e >= low_threshold) & (e > 0))
    fires = np.flatnonzero(burn)
    if avail.size == 0 or fires.size == 0:
        return out
    copies = math.ceil(avail.size / fires.size)
    cols = np.repeat(fires, copies)
    dist = np.linalg.norm(p[avail, None, :] - c[None, cols, :], axis=-1)
    cost = dist * (recharge_to / e[avail])[:, None]
    rows, picked = linear_sum_assignment(cost)
    out[avail[rows]] = cols[picked]
    return out
