"""Barrier functions of §2.6 and the linear rows they impose on the stacked input.

This module owns the barrier values and gradients (robot-robot, robot-obstacle, arena
boundary), the class-K functions (the paper's linear ``alpha h`` and the Robotarium's
``gamma h^3``) and the split of pair rows for the decentralised filter.  It builds no QP and
calls no solver; :mod:`apfcheck.cbf.qp` and :mod:`apfcheck.cbf.fast` do.

Every row encodes one CBF condition ``grad h^T u + kappa(h) >= 0`` written as
``-grad_i^T u_i - grad_j^T u_j <= kappa(h)``, over at most two robots ``i`` and ``j``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from apfcheck.errors import InvalidArgument

__all__ = [
    "KIND_BOUNDARY",
    "KIND_OBSTACLE",
    "KIND_PAIR",
    "BarrierRows",
    "all_pairs",
    "boundary_barriers",
    "class_k",
    "concat_rows",
    "obstacle_barriers",
    "pair_barriers",
    "split_pairs",
]

#: Row kinds stored in :attr:`BarrierRows.kind`.
KIND_PAIR, KIND_OBSTACLE, KIND_BOUNDARY = 0, 1, 2


def _frozen(a: np.ndarray) -> np.ndarray:
    if not a.flags.c_contiguous:
        a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class BarrierRows:
    """Barrier values and gradients, one row per CBF condition.

    Parameters
    ----------
    kind
        ``(m,)`` int: :data:`KIND_PAIR`, :data:`KIND_OBSTACLE` or :data:`KIND_BOUNDARY`.
    i
        ``(m,)`` int: the first robot of each row.
    j
        ``(m,)`` int: the second robot, or ``-1`` when the row involves robot ``i`` only.
    grad_i, grad_j
        ``(m, 2)``: ``dh/dp_i`` and ``dh/dp_j`` (``grad_j`` is zero when ``j == -1``).
    h
        ``(m,)``: the barrier values at the current positions.

    Examples
    --------
    >>> rows = pair_barriers(np.array([[0.0, 0.0], [1.0, 0.0]]), d_min=0.5)
    >>> rows.h.tolist(), rows.grad_i.tolist()
    ([0.75], [[-2.0, 0.0]])
    """

    kind: np.ndarray
    i: np.ndarray
    j: np.ndarray
    grad_i: np.ndarray
    grad_j: np.ndarray
    h: np.ndarray

    def __post_init__(self) -> None:
        for name in ("kind", "i", "j", "grad_i", "grad_j", "h"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))

    def __len__(self) -> int:
        return int(self.h.shape[0])

    def select(self, keep: np.ndarray) -> BarrierRows:
        """Return the rows where the boolean or index array ``keep`` selects them."""
        return BarrierRows(self.kind[keep], self.i[keep], self.j[keep], self.grad_i[keep],
                           self.grad_j[keep], self.h[keep])


_PAIRS: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def all_pairs(n_robots: int) -> tuple[np.ndarray, np.ndarray]:
    """Return read-only index arrays ``(I, J)`` of every pair ``i < j``, in row-major order.

    Examples
    --------
    >>> [a.tolist() for a in all_pairs(3)]
    [[0, 0, 1], [1, 2, 2]]
    """
    got = _PAIRS.get(n_robots)
    if got is None:
        # Cached: the filter is called every step with the same team size.
        got = tuple(_frozen(a) for a in np.triu_indices(n_robots, k=1))
        _PAIRS[n_robots] = got
    return got


def pair_barriers(positions: np.ndarray, *, d_min: float) -> BarrierRows:
    """Robot-robot barriers ``h_ij = ||p_i - p_j||^2 - d_min^2`` for every pair ``i < j``.

    Parameters
    ----------
    positions
        ``(N, 2)`` robot positions.
    d_min
        Minimum allowed centre distance.

    Returns
    -------
    BarrierRows
        ``N (N - 1) / 2`` rows with ``grad_i = 2 (p_i - p_j) = -grad_j``.
    """
    i, j = all_pairs(positions.shape[0])
    d = positions[i] - positions[j]
    h = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] - d_min * d_min
    return BarrierRows(np.zeros(i.shape, dtype=np.int8), i, j, 2.0 * d, -2.0 * d, h)


def obstacle_barriers(positions: np.ndarray, obstacles: np.ndarray) -> BarrierRows:
    """Robot-obstacle barriers ``h = ||p_i - c||^2 - r_safe^2``; obstacles never move.

    Parameters
    ----------
    positions
        ``(N, 2)`` robot positions.
    obstacles
        ``(M, 3)`` rows of ``x, y, r_safe``.

    Returns
    -------
    BarrierRows
        ``N M`` rows ordered robot-major, each involving one robot only.

    Examples
    --------
    >>> rows = obstacle_barriers(np.array([[0.0, 0.0]]), np.array([[0.0, 1.0, 0.5]]))
    >>> rows.h.tolist(), rows.j.tolist()
    ([0.75], [-1])
    """
    n, m = positions.shape[0], obstacles.shape[0]
    i = np.repeat(np.arange(n), m)
    k = np.tile(np.arange(m), n)
    d = positions[i] - obstacles[k, :2]
    h = np.einsum("ij,ij->i", d, d) - obstacles[k, 2] ** 2
    return BarrierRows(np.full(i.shape, KIND_OBSTACLE, dtype=np.int8), i, np.full_like(i, -1),
                       2.0 * d, np.zeros_like(d), h)


_BOUNDARY_NORMALS = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])


def boundary_barriers(positions: np.ndarray, bounds: np.ndarray) -> BarrierRows:
    """Arena barriers ``x - xmin, xmax - x, y - ymin, ymax - y`` for every robot.

    The barriers are affine, so their CBF rows are exact half-planes on the velocity.  Shrink
    ``bounds`` by the robot radius beforehand if robot bodies, not centres, must stay inside.

    Parameters
    ----------
    positions
        ``(N, 2)`` robot positions.
    bounds
        ``(4,)``: ``xmin, xmax, ymin, ymax``.

    Examples
    --------
    >>> rows = boundary_barriers(np.array([[0.5, 0.0]]), np.array([-1.0, 1.0, -1.0, 1.0]))
    >>> rows.h.tolist()
    [1.5, 0.5, 1.0, 1.0]
    """
    n = positions.shape[0]
    i = np.repeat(np.arange(n), 4)
    x, y = positions[:, 0], positions[:, 1]
    h = np.stack([x - bounds[0], bounds[1] - x, y - bounds[2], bounds[3] - y], axis=1).ravel()
    grad = np.tile(_BOUNDARY_NORMALS, (n, 1))
    return BarrierRows(np.full(i.shape, KIND_BOUNDARY, dtype=np.int8), i, np.full_like(i, -1),
                       grad, np.zeros_like(grad), h)


def concat_rows(parts: list[BarrierRows]) -> BarrierRows:
    """Stack several :class:`BarrierRows` into one (pairs first, in the order given)."""
    if len(parts) == 1:
        return parts[0]
    return BarrierRows(*(np.concatenate([getattr(p, name) for p in parts])
                         for name in ("kind", "i", "j", "grad_i", "grad_j", "h")))


def split_pairs(rows: BarrierRows, *, share: float = 0.5) -> tuple[BarrierRows, np.ndarray]:
    """Split each pair row into one row per robot, for the decentralised filter.

    Robot ``i`` enforces ``grad_i^T u_i + share kappa(h) >= 0`` and robot ``j`` its mirror
    image.  With ``share = 1/2`` the two halves add up to the centralised pair condition, so
    the decentralised filter is never less safe than the centralised one; the paper's literal
    per-robot QP (each robot enforcing the full ``alpha h``) is ``share = 1``, which doubles
    the effective decay rate.

    Returns
    -------
    rows, scale
        The single-robot rows and the ``(m',)`` factor that multiplies each row's
        ``kappa(h)`` (``share`` for split pair rows, 1 otherwise).
    """
    pair = rows.kind == KIND_PAIR
    other = rows.select(~pair)
    p = rows.select(pair)
    zeros = np.zeros_like(p.grad_i)
    minus = np.full_like(p.i, -1)
    first = BarrierRows(p.kind, p.i, minus, p.grad_i, zeros, p.h)
    second = BarrierRows(p.kind, p.j, minus, p.grad_j, zeros, p.h)
    out = concat_rows([first, second, other])
    scale = np.concatenate([np.full(2 * len(p), share), np.ones(len(other))])
    return out, scale


def class_k(h: np.ndarray, *, form: str, gain: float) -> np.ndarray:
    """The extended class-K function of a form: ``gain h`` (linear) or ``gain h^3``.

    Both are odd and increasing with ``kappa(0) = 0``, so ``u = 0`` satisfies every row
    wherever ``h >= 0``.

    Examples
    --------
    >>> class_k(np.array([0.5, -0.5]), form="robotarium", gain=100.0).tolist()
    [12.5, -12.5]
    """
    if form == "linear":
        return gain * h
    if form == "robotarium":
        return gain * h ** 3
    raise InvalidArgument(f"form must be 'linear' or 'robotarium', got form={form!r}")
