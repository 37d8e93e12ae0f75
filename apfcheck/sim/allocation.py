"""Task allocation rules: which fire each robot fights.

``fixed-order`` (the published script) is evaluated inside the kernels: every robot that is not
low targets the first fire still burning.  ``nearest-energy`` (the paper's §1.8 and §2.4.1,
which give no formula) is defined here and solved with the Hungarian method; ``nearest`` (the
plain reading of §3's "reached the nearest fires") sends every available robot to its nearest
burning fire, with no cap per fire (ties go to the lower fire index).  This module must not
move robots.

The documented ``nearest-energy`` cost of robot ``i`` for fire ``f`` is

    c_if = ||p_i - f|| * recharge_to / battery_i,

distance weighted by the inverse state of charge, so a closer robot with more energy wins a
fire ("robots with higher energy levels and closer proximity are prioritized", §2.4.1).  Each
burning fire is offered ``ceil(n_available / n_burning)`` times, so the team splits evenly, and a
minimum-cost assignment is taken.  Robots that are low or depleted get ``-1`` (they go to the
dock).  The assignment is recomputed only when the set of available robots or burning fires
changes ("dynamic reallocation", §2.4.1), which keeps it from chattering between steps; the
same holds for ``nearest``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import linear_sum_assignment

from apfcheck.errors import InvalidArgument
from apfcheck.numerics import norm2, norm_from_squares, pair_norms

__all__ = ["NUMPY_COST_CELLS", "assign_rows", "nearest_energy_assignment"]

#: Cells of the ``nearest-energy`` cost matrix past which :func:`assign_rows` builds it in
#: numpy, one row at a time (8 bytes a cell), not as Python lists (about 48 bytes a cell:
#: 10,000 robots peaked at 5 GB).  Both give the same bits.
NUMPY_COST_CELLS = 1 << 14


def nearest_energy_assignment(points, battery, fire_centers, burning, *, low_threshold: float,
                              recharge_to: float, nearest: bool = False) -> np.ndarray:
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
    nearest
        Use the ``nearest`` rule (each robot its nearest burning fire, no cap) instead.

    Returns
    -------
    numpy.ndarray
        Fire index per robot, shape (N,), ``-1`` for an unassigned robot.

    Examples
    --------
    >>> nearest_energy_assignment([[0, 0], [1, 0]], [90, 90], [[0.9, 0], [0.1, 0]],
    ...                           [True, True], low_threshold=25, recharge_to=100).tolist()
    [1, 0]
    >>> nearest_energy_assignment([[0, 0], [0.2, 0]], [90, 90], [[0.9, 0], [0.1, 0]],
    ...                           [True, True], low_threshold=25, recharge_to=100,
    ...                           nearest=True).tolist()
    [1, 1]
    """
    p = np.asarray(points, dtype=float)
    e = np.asarray(battery, dtype=float)
    c = np.asarray(fire_centers, dtype=float).reshape(-1, 2)
    burn = np.asarray(burning, dtype=bool)
    if p.ndim != 2 or p.shape[1] != 2 or e.shape != (p.shape[0],) or burn.shape != (len(c),):
        raise InvalidArgument(f"expected points (N, 2), battery (N,), burning (F,), got "
                              f"{p.shape}, {e.shape}, {burn.shape} for F={len(c)}")
    return np.array(assign_rows(p.tolist(), e.tolist(), c.tolist(), burn.tolist(),
                                low_threshold, recharge_to, bool(nearest)), dtype=np.int64)


def assign_rows(points: list, battery: list, fire_centers: list, burning: list,
                low_threshold: float, recharge_to: float, nearest: bool = False) -> list[int]:
    """:func:`nearest_energy_assignment` on plain lists, unchecked (the simulator's hot path).

    A handful of robots and fires is far cheaper in scalar Python than in small numpy calls;
    the cost is computed exactly as written above (``sqrt(dx*dx + dy*dy) * recharge_to / e``),
    in numpy rows with the same operations past NUMPY_COST_CELLS cells.

    Examples
    --------
    >>> assign_rows([[0, 0], [1, 0]], [90, 90], [[0.9, 0], [0.1, 0]], [True, True], 25, 100)
    [1, 0]
    """
    out = [-1] * len(points)
    avail = [i for i, e in enumerate(battery) if e >= low_threshold and e > 0]
    fires = [f for f, b in enumerate(burning) if b]
    if not avail or not fires:
        return out
    if nearest:
        for i in avail:
            x, y = points[i]
            # min() keeps the first of equal distances: ties go to the lower fire index.
            out[i] = min(fires, key=lambda f: norm_from_squares(
                (x - fire_centers[f][0]) ** 2 + (y - fire_centers[f][1]) ** 2,
                x - fire_centers[f][0], y - fire_centers[f][1]))
        return out
    copies = math.ceil(len(avail) / len(fires))
    cols = [f for f in fires for _ in range(copies)]
    centers = [fire_centers[f] for f in cols]
    if len(avail) * len(cols) > NUMPY_COST_CELLS:
        cost = np.empty((len(avail), len(cols)))
        cx, cy = (np.array([c[k] for c in centers], dtype=float) for k in (0, 1))
        for r, i in enumerate(avail):
            x, y = points[i]
            cost[r] = pair_norms(x - cx, y - cy) * (recharge_to / battery[i])
    else:
        cost = []
        for i in avail:
            x, y = points[i]
            w = recharge_to / battery[i]
            cost.append([norm2(x - fx, y - fy) * w for fx, fy in centers])
    rows, picked = linear_sum_assignment(np.asarray(cost))
    for r, c in zip(rows.tolist(), picked.tolist(), strict=True):
        out[avail[r]] = cols[c]
    return out
