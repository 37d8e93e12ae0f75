"""The Robotarium barrier certificate's QP, solved exactly inside the simulator's kernels.

``min ||u - u_nom||^2`` subject to one row per robot pair, ``-2 d^T u_i + 2 d^T u_j <=
gamma h^3`` (``d = p_i - p_j``, ``h = ||d||^2 - r^2``), with ``u_nom`` first clipped to norm
0.2 per robot, as :func:`apfcheck.cbf.robotarium_certificate` states it.  With the identity
Hessian the problem is a projection onto a polyhedron, small (2N variables, N (N - 1) / 2
rows), so it is solved exactly: first by guessing that the rows the nominal input violates
are the active ones (accepted only when the KKT conditions verify, which for this strictly
convex problem makes it the optimum), else by a primal active-set method that starts from
``u = 0`` (feasible whenever every ``h >= 0``), keeps a linearly independent working set,
solves each equality subproblem by Cholesky, and stops at a KKT point that it verifies.
Where it cannot answer (a state with some ``h < 0``, where ``u = 0`` is infeasible; an
iteration limit; a failed factorisation; a KKT check out of tolerance) it says so and the
caller falls back to the Clarabel path, so an answer is either verified or not given.

Everything runs on caller-provided work arrays (the kernels never allocate).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from apfcheck.numerics import norm2, register_with_numba

try:  # numba is optional (as for the simulator's kernels): it only makes the same code fast.
    import numba

    register_with_numba()

    try:
        from numba.core.options import DefaultOptions

        _NRT = {"_nrt": False} if hasattr(DefaultOptions, "_nrt") else {}
        # The stages are inlined into robotarium_qp and it into the simulator's step (LLVM
        # does not always choose to): one solve is one body of loops, with no calls that
        # pass the nine work arrays.
        _INLINE = {"forceinline": True} if hasattr(DefaultOptions, "forceinline") else {}
    except ImportError:  # pragma: no cover - depends on numba's internals
        _NRT = _INLINE = {}

    def _jit(fn):
        return numba.njit(cache=True, nogil=True, error_model="numpy", **_NRT, **_INLINE)(fn)
except ImportError:  # pragma: no cover - exercised only where numba is absent
    def _jit(fn):
        return fn

__all__ = ["QP_FAILED", "QP_INFEASIBLE_START", "QP_OPTIMAL", "QP_TRIVIAL", "QPWork", "qp_slot",
           "qp_work", "robotarium_qp", "solve_robotarium"]

QP_OPTIMAL = 0          #: solved, KKT verified
QP_TRIVIAL = 1          #: the clipped nominal input already satisfies every row
QP_INFEASIBLE_START = -1  #: some h < 0: no feasible start, left to the fallback
QP_FAILED = -2          #: iteration limit, factorisation or KKT check failed
MAX_ITER = 100
#: KKT acceptance: row violation relative to (1 + |b|), multiplier sign.
FEAS_TOL = 1e-12
DUAL_TOL = 1e-12
MAGNITUDE_LIMIT = 0.2


class QPWork(NamedTuple):
    """Work arrays of one problem with ``n`` robots, ``m = n (n - 1) / 2`` rows and
    ``2n`` variables (a batch of problems holds each with one more leading axis).

    The kernels take this record (numba accepts named tuples of arrays) rather than nine
    array parameters.
    """

    A: np.ndarray     #: (m, 2n) row matrix
    bb: np.ndarray    #: (m,) right-hand sides ``gamma h^3``
    work: np.ndarray  #: (m,) int64 row indices: the violated rows, then the working set
    G: np.ndarray     #: (m, m) Gram matrix of the working rows, factorised in place
    mu: np.ndarray    #: (m,) multipliers of the working rows
    x0: np.ndarray    #: (2n,) the clipped nominal input
    x: np.ndarray     #: (2n,) the active-set iterate
    xs: np.ndarray    #: (2n,) the equality subproblem's solution
    rhs: np.ndarray   #: (m,) the subproblem's right-hand side


def qp_work(n: int, batch: int | None = None) -> QPWork:
    """Work arrays for :func:`robotarium_qp` with ``n`` robots; with ``batch``, for that many
    problems (each array with a leading axis of that length, see :func:`qp_slot`).

    Examples
    --------
    >>> w = qp_work(3, batch=4)
    >>> w.A.shape, w.work.dtype.name, qp_work(3).A.shape
    ((4, 3, 6), 'int64', (3, 6))
    """
    m = n * (n - 1) // 2
    lead = () if batch is None else (batch,)
    return QPWork(*(np.zeros(lead + shape, dtype) for shape, dtype in (
        ((m, 2 * n), np.float64), ((m,), np.float64), ((m,), np.int64), ((m, m), np.float64),
        ((m,), np.float64), ((2 * n,), np.float64), ((2 * n,), np.float64),
        ((2 * n,), np.float64), ((m,), np.float64))))


@_jit
def qp_slot(w, b):
    """The work arrays of problem ``b`` of a batch ``w`` (views, no copy)."""
    return QPWork(w.A[b], w.bb[b], w.work[b], w.G[b], w.mu[b], w.x0[b], w.x[b], w.xs[b],
                  w.rhs[b])


@_jit
def _eqp(w, k, nv):
    """Equality subproblem on the rows work[:k]: xs = x0 - A_W^T mu / 2 with
    (A_W A_W^T / 2) mu = A_W x0 - b_W, by Cholesky.  False when G is not positive definite."""
    A, bb, work, G, mu, x0, xs, rhs = w.A, w.bb, w.work, w.G, w.mu, w.x0, w.xs, w.rhs
    for a in range(k):
        ra = work[a]
        s = 0.0
        for c in range(nv):
            s += A[ra, c] * x0[c]
        rhs[a] = s - bb[ra]
        for e in range(a + 1):
            re = work[e]
            s = 0.0
            for c in range(nv):
                s += A[ra, c] * A[re, c]
            G[a, e] = 0.5 * s
    # Cholesky G = L L^T in place (lower triangle).
    for a in range(k):
        s = G[a, a]
        for e in range(a):
            s -= G[a, e] * G[a, e]
        if not s > 0.0:
            return False
        G[a, a] = math.sqrt(s)
        for f in range(a + 1, k):
            t = G[f, a]
            for e in range(a):
                t -= G[f, e] * G[a, e]
            G[f, a] = t / G[a, a]
    for a in range(k):
        s = rhs[a]
        for e in range(a):
            s -= G[a, e] * mu[e]
        mu[a] = s / G[a, a]
    for a in range(k - 1, -1, -1):
        s = mu[a]
        for e in range(a + 1, k):
            s -= G[e, a] * mu[e]
        mu[a] = s / G[a, a]
    for c in range(nv):
        s = x0[c]
        for a in range(k):
            s -= 0.5 * A[work[a], c] * mu[a]
        xs[c] = s
    return True


@_jit
def robotarium_qp(pts, u, gamma, radius, w):
    """Filter ``u`` (N, 2) in place at control points ``pts`` (N, 2); return a status code.

    ``w`` is a :class:`QPWork` for N robots.  On QP_OPTIMAL and QP_TRIVIAL ``u`` holds the
    answer; otherwise ``u`` is unchanged.
    """
    n = pts.shape[0]
    nv = 2 * n
    _clip_nominal(u, w.x0, n)
    nviol, neg = _rows_and_test(pts, gamma, radius, w)
    if nviol == 0:
        _set_input(u, w.x0, n)
        return QP_TRIVIAL
    m = _dense_rows(pts, w.A)
    if _guess_holds(w, nviol, m, nv):
        _set_input(u, w.xs, n)
        return QP_OPTIMAL
    if neg:
        return QP_INFEASIBLE_START
    status = _active_set(w, m, nv)
    if status == QP_OPTIMAL:
        _set_input(u, w.x, n)
    return status


@_jit
def _clip_nominal(u, x0, n):
    """x0 = the n rows of u, each clipped to norm MAGNITUDE_LIMIT, as one vector."""
    for i in range(n):
        ux, uy = u[i, 0], u[i, 1]
        norm = norm2(ux, uy)  # sqrt(ux*ux + uy*uy) bit for bit unless the squares overflow
        if norm > MAGNITUDE_LIMIT:
            ux *= MAGNITUDE_LIMIT / norm
            uy *= MAGNITUDE_LIMIT / norm
        x0[2 * i] = ux
        x0[2 * i + 1] = uy


@_jit
def _set_input(u, v, n):
    """The n rows of u = the vector v (2n,)."""
    for i in range(n):
        u[i, 0] = v[2 * i]
        u[i, 1] = v[2 * i + 1]


@_jit
def _rows_and_test(pts, gamma, radius, w):
    """Every row's right-hand side into ``w.bb`` and the rows the clipped nominal input
    violates into ``w.work``; returns their count and whether some ``h < 0``.

    The dense row matrix is not needed for the test (the sum is the dense product's, term
    for term), so :func:`_dense_rows` writes it only when some row binds.
    """
    x0, bb, work = w.x0, w.bb, w.work
    n = pts.shape[0]
    m = 0
    neg = False
    nviol = 0
    for i in range(n - 1):
        for j in range(i + 1, n):
            dx = pts[i, 0] - pts[j, 0]
            dy = pts[i, 1] - pts[j, 1]
            h = (dx * dx + dy * dy) - radius * radius
            if h < 0.0:
                neg = True
            bb[m] = gamma * h * h * h
            s = -2.0 * dx * x0[2 * i] + -2.0 * dy * x0[2 * i + 1]
            s = s + 2.0 * dx * x0[2 * j] + 2.0 * dy * x0[2 * j + 1]
            if s > bb[m]:
                work[nviol] = m
                nviol += 1
            m += 1
    return nviol, neg


@_jit
def _dense_rows(pts, A):
    """The row matrix, one row ``[-2 d^T at i, 2 d^T at j]`` per pair; returns the count."""
    n = pts.shape[0]
    nv = 2 * n
    m = 0
    for i in range(n - 1):
        for j in range(i + 1, n):
            dx = pts[i, 0] - pts[j, 0]
            dy = pts[i, 1] - pts[j, 1]
            for c in range(nv):
                A[m, c] = 0.0
            A[m, 2 * i] = -2.0 * dx
            A[m, 2 * i + 1] = -2.0 * dy
            A[m, 2 * j] = 2.0 * dx
            A[m, 2 * j + 1] = 2.0 * dy
            m += 1
    return m


@_jit
def _rows_hold(A, bb, x, m, nv):
    """Whether x satisfies every row to FEAS_TOL relative to (1 + |b|)."""
    for r in range(m):
        s = 0.0
        for c in range(nv):
            s += A[r, c] * x[c]
        if s - bb[r] > FEAS_TOL * (1.0 + abs(bb[r])):
            return False
    return True


@_jit
def _guess_holds(w, nviol, m, nv):
    """Solve with the violated rows as the active set; True (the answer in ``w.xs``) when the
    KKT conditions hold, which makes it the optimum: the problem is strictly convex."""
    if not _eqp(w, nviol, nv):
        return False
    for a in range(nviol):
        if w.mu[a] < -DUAL_TOL:
            return False
    return _rows_hold(w.A, w.bb, w.xs, m, nv)


@_jit
def _active_set(w, m, nv):
    """The primal active-set method from ``x = 0`` (feasible when every ``h >= 0``); the
    answer in ``w.x`` on QP_OPTIMAL, else QP_FAILED."""
    x, xs, mu, work = w.x, w.xs, w.mu, w.work
    for c in range(nv):
        x[c] = 0.0
    k = 0  # working set size; rows in work[:k]
    for _ in range(MAX_ITER):
        if not _eqp(w, k, nv):
            return QP_FAILED
        moving = False
        for c in range(nv):
            if xs[c] != x[c]:
                moving = True
                break
        if not moving:
            worst, wa = -DUAL_TOL, -1
            for a in range(k):
                if mu[a] < worst:
                    worst, wa = mu[a], a
            if wa < 0:
                # KKT check: every row holds (to rounding), multipliers non-negative.
                return QP_OPTIMAL if _rows_hold(w.A, w.bb, x, m, nv) else QP_FAILED
            for a in range(wa, k - 1):
                work[a] = work[a + 1]
            k -= 1
            continue
        alpha, block = _ratio_test(w, k, m, nv)
        if block < 0:
            for c in range(nv):
                x[c] = xs[c]
        else:
            for c in range(nv):
                x[c] += alpha * (xs[c] - x[c])
            work[k] = block
            k += 1
    return QP_FAILED


@_jit
def _ratio_test(w, k, m, nv):
    """The longest step from ``w.x`` toward ``w.xs`` (at most 1) that keeps every row outside
    the working set ``w.work[:k]``, and the row that blocks it (-1: none)."""
    A, bb, work, x, xs = w.A, w.bb, w.work, w.x, w.xs
    alpha, block = 1.0, -1
    for r in range(m):
        inw = False
        for a in range(k):
            if work[a] == r:
                inw = True
                break
        if inw:
            continue
        ap = 0.0
        ax = 0.0
        for c in range(nv):
            ap += A[r, c] * (xs[c] - x[c])
            ax += A[r, c] * x[c]
        if ap > 0.0:
            step = (bb[r] - ax) / ap
            if step < alpha:
                alpha, block = max(step, 0.0), r
    return alpha, block


def solve_robotarium(points, u_nominal, *, gamma: float = 100.0, radius: float = 0.17
                     ) -> tuple[np.ndarray, int]:
    """The compiled solve from Python: ``(u, status)`` for ``(N, 2)`` inputs.

    Examples
    --------
    >>> import numpy as np
    >>> u, status = solve_robotarium(np.array([[0.0, 0.0], [0.2, 0.0]]),
    ...                              np.array([[1.0, 0.0], [-1.0, 0.0]]))
    >>> status, bool(abs(u[0, 0] - 100 * (0.04 - 0.17**2) ** 3 / 0.8) < 1e-12)
    (0, True)
    """
    pts = np.array(points, dtype=float)
    u = np.array(u_nominal, dtype=float)
    status = robotarium_qp(pts, u, float(gamma), float(radius), qp_work(pts.shape[0]))
    return u, int(status)
