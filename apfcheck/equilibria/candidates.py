"""Candidate critical points of one robot's potential: a vectorised Newton multistart.

This module only proposes points; nothing here is a proof. ``certify.py`` turns candidates into
certified enclosures and proves that no other critical point exists.
"""

from __future__ import annotations

import numpy as np

__all__ = ["newton_candidates", "newton_refine", "start_points"]


def start_points(bounds, groups, *, n_grid: int) -> np.ndarray:
    """Multistart points, shape ``(n, 2)``: an ``n_grid x n_grid`` grid over the arena plus
    rings around each repeller, where the interesting critical points sit.

    Examples
    --------
    >>> start_points((-1, 1, -1, 1), (), n_grid=3).shape
    (9, 2)
    """
    xmin, xmax, ymin, ymax = bounds
    xs = np.linspace(xmin, xmax, n_grid)
    ys = np.linspace(ymin, ymax, n_grid)
    pts = [np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)]
    angles = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
    for g in groups:
        rho0 = max(g.rho0)
        for frac in (0.4, 0.8, 1.05):
            r = g.offset + frac * rho0
            ring = np.stack([g.center[0] + r * np.cos(angles),
                             g.center[1] + r * np.sin(angles)], axis=-1)
            pts.append(ring)
    out = np.concatenate(pts)
    keep = ((out[:, 0] >= xmin) & (out[:, 0] <= xmax) & (out[:, 1] >= ymin)
            & (out[:, 1] <= ymax))
    return out[keep]


def newton_refine(f, q: np.ndarray, goal, *, iterations: int = 40, max_step: float = 0.05
                  ) -> np.ndarray:
    """Damped Newton on grad U = 0 from every row of ``q`` (shape ``(n, 2)``) at once.

    Steps are clipped to ``max_step`` so a start near a pole cannot jump across the arena;
    rows whose Hessian is singular take a gradient step instead.
    """
    q = np.array(q, dtype=float)
    goal = np.asarray(goal, dtype=float)
    for _ in range(iterations):
        g = f.gradient(q, goal)
        h = f.hessian(q, goal)
        det = h[:, 0, 0] * h[:, 1, 1] - h[:, 0, 1] * h[:, 1, 0]
        ok = np.isfinite(det) & (np.abs(det) > 1e-300)
        safe = np.where(ok, det, 1.0)
        step = np.stack([(h[:, 1, 1] * g[:, 0] - h[:, 0, 1] * g[:, 1]) / safe,
                         (-h[:, 1, 0] * g[:, 0] + h[:, 0, 0] * g[:, 1]) / safe], axis=-1)
        step = np.where(ok[:, None], step, 1e-3 * g)
        step = np.where(np.isfinite(step), step, 0.0)
        norm = np.linalg.norm(step, axis=1)
        scale = np.where(norm > max_step, max_step / np.maximum(norm, 1e-300), 1.0)
        q = q - step * scale[:, None]
    return q


def newton_candidates(f, starts: np.ndarray, goal, bounds, *, iterations: int = 30,
                      tol: float = 1e-9) -> np.ndarray:
    """Distinct points where Newton from ``starts`` converged, shape ``(k, 2)``.

    A point counts when ``|grad U| <= tol * (1 + |H|)`` there and it lies in the arena.
    """
    q = newton_refine(f, starts, goal, iterations=iterations)
    xmin, xmax, ymin, ymax = bounds
    with np.errstate(invalid="ignore"):
        g = np.linalg.norm(f.gradient(q, goal), axis=1)
        h = np.abs(f.hessian(q, goal)).reshape(len(q), -1).max(axis=1)
        good = (np.isfinite(g) & (g <= tol * (1 + h)) & (q[:, 0] >= xmin) & (q[:, 0] <= xmax)
                & (q[:, 1] >= ymin) & (q[:, 1] <= ymax))
    pts = q[good]
    if len(pts) == 0:
        return pts.reshape(0, 2)
    # Points closer than ~1e-7 are the same zero; snap to a grid and keep the first of each.
    _, first = np.unique(np.round(pts / 1e-7).astype(np.int64), axis=0, return_index=True)
    return pts[np.sort(first)]
