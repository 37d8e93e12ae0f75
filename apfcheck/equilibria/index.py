"""Winding numbers of grad U along closed curves, certified segment by segment.

The completeness cross-check (``complete`` in docs/json.md) compares the index sum of the
critical points found with the winding number of grad U along the boundary of the domain (the
arena minus the holes cut around the poles). Along a straight segment the angle of grad U
changes by less than pi when an interval enclosure proves ``d . grad U > 0`` for one fixed
``d`` on the whole segment; the change is then the principal value of the difference of the end
angles. Segments are split until that holds, so the winding is a proof, not a sampled estimate.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from apfcheck.equilibria._codac import with_interval_rounding

__all__ = ["domain_cells", "domain_winding", "hole_winding", "outer_winding", "segment_angle"]


def _angle(v: np.ndarray) -> float:
    return math.atan2(float(v[1]), float(v[0]))


def _point_gradient(im, v, goal) -> np.ndarray:
    # The midpoint of the polar enclosure on a degenerate box: a float gradient, cheaper than
    # a numpy call for one point. Only directions are taken from it; the proof is the
    # enclosure test below.
    gx, gy = im.polar_gradient(((v[0], v[0]), (v[1], v[1])), goal)
    return np.array([gx.mid(), gy.mid()])


@with_interval_rounding
def segment_angle(im, goal, a, b, *, max_depth: int = 30) -> float | None:
    """Certified change of the angle of grad U from ``a`` to ``b`` (an axis-parallel
    segment), or None when some piece could not be certified (e.g. a zero on the segment).

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> from apfcheck.equilibria.intervals import IntervalModel
    >>> im = IntervalModel.from_scenario(load_scenario("paper"))
    >>> round(segment_angle(im, (0.0, 0.0), (1.0, -1.0), (1.0, 1.0)), 6)  # pi/2 on x = 1
    1.570796
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    stack = [(a, b, 0)]
    total = 0.0
    while stack:
        p, q, depth = stack.pop()
        gp, gq, gm = (_point_gradient(im, v, goal) for v in (p, q, (p + q) / 2))
        norm = float(np.linalg.norm(gm))
        if np.all(np.isfinite([*gp, *gq, *gm])) and norm > 0:
            d = gm / norm
            box = ((min(p[0], q[0]), max(p[0], q[0])), (min(p[1], q[1]), max(p[1], q[1])))
            if im.directional(box, goal, d).lb() > 0:
                delta = _angle(gq) - _angle(gp)
                total += (delta + math.pi) % (2 * math.pi) - math.pi
                continue
        if depth >= max_depth:
            return None
        m = (p + q) / 2
        # Push the second half first so pieces are summed in order (order does not matter
        # for the sum, but it keeps debugging output readable).
        stack.append((m, q, depth + 1))
        stack.append((p, m, depth + 1))
    return total


@with_interval_rounding
def outer_winding(im, goal, bounds) -> int | None:
    """Winding number of grad U along the arena boundary, counter-clockwise, or None.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> from apfcheck.equilibria.intervals import IntervalModel
    >>> im = IntervalModel.from_scenario(load_scenario("paper"))
    >>> outer_winding(im, (0.9, -0.9), (-1.0, 1.0, -1.0, 1.0))
    1
    """
    xmin, xmax, ymin, ymax = bounds
    corners = [(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax), (xmin, ymin)]
    return _winding_along(im, goal, itertools.pairwise(corners))


def _grid(rects):
    xs = sorted({v for r in rects for v in r[:2]})
    ys = sorted({v for r in rects for v in r[2:]})

    def inside(i: int, j: int) -> bool:
        if not (0 <= i < len(xs) - 1 and 0 <= j < len(ys) - 1):
            return False
        mx, my = (xs[i] + xs[i + 1]) / 2, (ys[j] + ys[j + 1]) / 2
        return any(r[0] < mx < r[1] and r[2] < my < r[3] for r in rects)

    return xs, ys, inside


def domain_cells(rects) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Disjoint boxes ``((xlo, xhi), (ylo, yhi))`` whose union is the union of ``rects``
    (each ``(xmin, xmax, ymin, ymax)``): the first rectangle whole, then the cells of the
    coordinate grid that lie in a later rectangle and outside the earlier ones.

    Examples
    --------
    >>> domain_cells([(-1.0, 1.0, -1.0, 1.0)])
    [((-1.0, 1.0), (-1.0, 1.0))]
    >>> domain_cells([(-1.0, 1.0, -1.0, 1.0), (-1.5, -0.5, 0.0, 0.5)])
    [((-1.0, 1.0), (-1.0, 1.0)), ((-1.5, -1.0), (0.0, 0.5))]
    """
    first = rects[0]
    cells = [((first[0], first[1]), (first[2], first[3]))]
    if len(rects) == 1:
        return cells
    xs, ys, inside = _grid(rects)
    for j, i in itertools.product(range(len(ys) - 1), range(len(xs) - 1)):
        mx, my = (xs[i] + xs[i + 1]) / 2, (ys[j] + ys[j + 1]) / 2
        if inside(i, j) and not (first[0] < mx < first[1] and first[2] < my < first[3]):
            cells.append(((xs[i], xs[i + 1]), (ys[j], ys[j + 1])))
    return cells


@with_interval_rounding
def domain_winding(im, goal, rects) -> int | None:
    """Winding number of grad U along the outline of the union of ``rects`` (each
    ``(xmin, xmax, ymin, ymax)``), counter-clockwise, or None.

    One rectangle is :func:`outer_winding`. For a union the outline is the set of edges of
    the coordinate grid between a cell inside the union and one outside, each run with the
    inside on its left; the angle changes along them add up to the winding along the outline.
    Edges inside the union are never crossed, so a zero of grad U there does no harm.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> from apfcheck.equilibria.intervals import IntervalModel
    >>> im = IntervalModel.from_scenario(load_scenario("paper"))
    >>> domain_winding(im, (0.9, -0.9), [(-1.0, 1.0, -1.0, 1.0), (-1.2, -0.8, 0.4, 0.6)])
    1
    """
    if len(rects) == 1:
        return outer_winding(im, goal, rects[0])
    xs, ys, inside = _grid(rects)
    pieces = []
    for i, j in itertools.product(range(len(xs)), range(len(ys) - 1)):
        left, right = inside(i - 1, j), inside(i, j)
        if left != right:  # a vertical edge; going up keeps the left cell on the left
            a, b = (xs[i], ys[j]), (xs[i], ys[j + 1])
            pieces.append((a, b) if left else (b, a))
    for i, j in itertools.product(range(len(xs) - 1), range(len(ys))):
        below, above = inside(i, j - 1), inside(i, j)
        if below != above:  # a horizontal edge; going right keeps the cell above on the left
            a, b = (xs[i], ys[j]), (xs[i + 1], ys[j])
            pieces.append((a, b) if above else (b, a))
    return _winding_along(im, goal, pieces)


def _winding_along(im, goal, segments) -> int | None:
    """Certified winding number of grad U along a closed chain of oriented ``segments``
    ``(a, b)``, or None where a segment's angle could not be certified."""
    total = 0.0
    for a, b in segments:
        piece = segment_angle(im, goal, a, b)
        if piece is None:
            return None
        total += piece
    turns = total / (2 * math.pi)
    k = round(turns)
    return k if abs(turns - k) < 1e-6 else None


def hole_winding() -> int:
    """Winding number of grad U along the boundary circle of a proved hole: always +1.

    A hole is a disc around a pole on which ``e_r . grad U < 0`` is proved (see
    :meth:`IntervalModel.radial_bound`), so on its circle grad U points strictly inward and
    the straight-line homotopy to ``-e_r`` has no zero; ``-e_r`` turns once.
    """
    return 1
