"""Figure data: U and grad U on a regular grid, with the free-space mask (paper Figs 1-3).

Computation only; another module renders the vector-field, contour and surface figures.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from apfcheck.errors import InvalidArgument

__all__ = ["FieldGrid", "field_grid", "free_mask"]


def free_mask(scenario, q: np.ndarray) -> np.ndarray:
    """Where a robot centre may stand: in the arena and clear of every tree body (robot radius
    included). ``q`` has shape ``(..., 2)``; the result has shape ``(...)``."""
    q = np.asarray(q, dtype=float)
    xmin, xmax, ymin, ymax = scenario.arena.bounds
    ok = (q[..., 0] >= xmin) & (q[..., 0] <= xmax) & (q[..., 1] >= ymin) & (q[..., 1] <= ymax)
    r = scenario.robots.radius
    for t in scenario.trees:
        ok &= np.hypot(q[..., 0] - t.center[0], q[..., 1] - t.center[1]) > t.radius + r
    return ok


@dataclass(frozen=True, eq=False)
class FieldGrid:
    """U and grad U sampled on a grid.

    ``x`` (n,), ``y`` (n,); ``U`` (n, n) and ``grad`` (n, n, 2) indexed ``[iy, ix]``;
    ``free`` (n, n) is the free-space mask (U is ``inf``/``nan`` at poles). The force a robot
    feels is ``-grad``. ``critical_points`` is filled when asked for.
    """

    goal: tuple[float, float]
    x: np.ndarray
    y: np.ndarray
    U: np.ndarray
    grad: np.ndarray
    free: np.ndarray
    critical_points: tuple = ()


def field_grid(scenario, goal, *, n: int = 121, parked: Sequence[Sequence[float]] = (),
               with_critical_points: bool = False) -> FieldGrid:
    """Sample U and grad U of one robot on an ``n x n`` grid over the arena.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> fg = field_grid(load_scenario("paper"), (0.9, -0.9), n=11)
    >>> fg.U.shape, fg.grad.shape, bool(fg.free.any())
    ((11, 11), (11, 11, 2), True)
    """
    if not isinstance(n, int) or isinstance(n, bool) or n < 2:
        raise InvalidArgument(f"n must be an int >= 2, got n={n!r}")
    from apfcheck.equilibria.certify import check_goal, interval_model

    goal = check_goal(goal)
    xmin, xmax, ymin, ymax = scenario.arena.bounds
    x = np.linspace(xmin, xmax, n)
    y = np.linspace(ymin, ymax, n)
    q = np.stack(np.meshgrid(x, y), axis=-1)  # (n, n, 2), [iy, ix]
    f = interval_model(scenario, parked=parked).model.numpy
    g = np.asarray(goal)
    U = f.value(q, g)
    grad = f.gradient(q, g)
    free = free_mask(scenario, q) & np.isfinite(U) & np.all(np.isfinite(grad), axis=-1)
    cps = ()
    if with_critical_points:
        from apfcheck.equilibria.certify import find_critical_points

        cps = find_critical_points(scenario, goal, parked=parked).critical_points
    return FieldGrid(goal, x, y, U, grad, free, cps)
