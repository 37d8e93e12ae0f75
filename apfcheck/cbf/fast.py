"""Fast path of the safety filter: exact row pruning, sparse assembly, direct Clarabel.

This module owns the conic form of the filter QP that Clarabel solves directly,

    minimise  ||u - u_nom||^2      (P = 2 I, q = -2 u_nom over the stacked u, shape (2N,))
    subject to A_lin u <= kappa     (one row per CBF condition, nonnegative cone)
               ||u_i|| <= max_speed (one exact 3-dimensional second-order cone per robot),

the pruning rules that drop rows which provably cannot bind, and the active-set polish that
turns an interior-point answer into the exact optimum.  It does not decide fallbacks
or build cvxpy problems; :mod:`apfcheck.cbf.filter` and :mod:`apfcheck.cbf.qp` do.

Pruning is exact: a row ``a^T u <= kappa`` is dropped only when it holds at the optimum of the
problem without it, so the pruned QP has the same solution as the full one.  Two sufficient
tests are used:

* speed test: with the cones kept, ``|a^T u| <= (||a_i|| + ||a_j||) max_speed``;
* ball test: when every ``kappa >= 0``, ``u = 0`` is feasible for any subset of rows, so the
  optimum of any relaxation lies in the ball ``||u - u_nom|| <= ||u_nom||`` and the row is
  implied when ``a^T u_nom + ||a|| ||u_nom|| <= kappa``.

Polish.  Near a speed cone an interior-point answer converges slowly in ``u`` (errors of
1e-7..1e-6 at tolerance 1e-9), which would break the 1e-6 agreement the filter promises.  So
every solve ends with :func:`polish`: from the solver's answer it guesses the active rows and
cones, solves the KKT equations of that equality-constrained problem by Newton's method, and
accepts the result only if it *verifies* the KKT conditions of the full problem (primal
feasibility of every row and cone, non-negative multipliers, zero stationarity residual); a
strictly convex QP has one KKT point, so a verified polish is the optimum.  If verification
fails after a few active-set corrections, the solver's own answer is kept and
``QPSolution.polished`` is False.
"""

from __future__ import annotations

from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from apfcheck.cbf.barriers import BarrierRows
from apfcheck.numerics import row_norms

__all__ = ["QPSolution", "assemble", "polish", "prune_rows", "row_products", "solve_fast",
           "status_name"]

#: Tolerance of the first Clarabel solve, whose answer only seeds the verified polish.
FIRST_TOL = 1e-7
#: Relative slack on the pruning tests, so round-off can never drop a row that binds.
PRUNE_SLACK = 1e-9


@dataclass(frozen=True)
class QPSolution:
    """Raw outcome of one filter QP (before any fallback).

    Parameters
    ----------
    u
        ``(N, 2)`` solver output (meaningless unless ``status`` starts with ``optimal``).
    status
        ``"optimal"``, ``"optimal_inaccurate"``, ``"infeasible"`` or ``"solver_error"``.
    solver_status
        The solver's own status name, e.g. ``"Solved"`` or ``"trivial"`` (no solve needed).
    n_rows, n_pruned
        CBF rows of the full problem, and how many of them pruning dropped.
    duals
        ``(n_rows,)`` multipliers of the CBF rows (zero for pruned rows).
    iterations
        Interior-point iterations (0 when no solve was needed).
    polished
        Whether :func:`polish` verified the KKT conditions of its answer.
    """

    u: np.ndarray
    status: str
    solver_status: str
    n_rows: int
    n_pruned: int
    duals: np.ndarray
    iterations: int
    polished: bool = False


def status_name(solver_status: str) -> str:
    """Map a Clarabel status name to the filter's status vocabulary.

    Examples
    --------
    >>> status_name("Solved"), status_name("AlmostSolved"), status_name("MaxIterations")
    ('optimal', 'optimal_inaccurate', 'solver_error')
    """
    if solver_status == "Solved":
        return "optimal"
    if solver_status == "AlmostSolved":
        return "optimal_inaccurate"
    if "PrimalInfeasible" in solver_status:
        return "infeasible"
    return "solver_error"


def _row_norms(rows: BarrierRows) -> tuple[np.ndarray, np.ndarray]:
    return row_norms(rows.grad_i), row_norms(rows.grad_j)


def prune_rows(rows: BarrierRows, rhs: np.ndarray, u_nominal: np.ndarray, *,
               max_speed: float | None, nominal_products: np.ndarray | None = None
               ) -> np.ndarray:
    """Return the boolean mask of rows to keep (see the module docstring for the tests).

    Parameters
    ----------
    rows
        The CBF rows.
    rhs
        ``(m,)`` right-hand sides ``kappa`` of ``A_lin u <= kappa``.
    u_nominal
        ``(N, 2)`` nominal input.
    max_speed
        Per-robot speed bound, or None when the QP has none.
    nominal_products
        ``A_lin u_nominal`` if the caller has it already.

    Examples
    --------
    >>> from apfcheck.cbf.barriers import pair_barriers
    >>> p = np.array([[0.0, 0.0], [0.3, 0.0], [1.5, 0.0]])
    >>> rows = pair_barriers(p, d_min=0.2)
    >>> prune_rows(rows, 1.0 * rows.h, np.zeros((3, 2)) + 0.05, max_speed=0.1).tolist()
    [True, False, False]
    """
    ni, nj = _row_norms(rows)
    slack = PRUNE_SLACK * (1.0 + np.abs(rhs))
    implied = np.zeros(len(rows), dtype=bool)
    if max_speed is not None:
        implied |= (ni + nj) * max_speed <= rhs - slack
    if len(rows) and rhs.min() >= 0:
        radius = float(np.sqrt(np.sum(u_nominal * u_nominal)))
        au = row_products(rows, u_nominal) if nominal_products is None else nominal_products
        implied |= au + np.sqrt(ni * ni + nj * nj) * radius <= rhs - slack
    return ~implied


def _coo_entries(rows: BarrierRows) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row, column and value of every nonzero of ``A_lin`` (no duplicates, since ``i != j``)."""
    m = len(rows)
    has_j = rows.j >= 0
    if has_j.all():
        r = np.repeat(np.arange(m), 4)
        c = np.empty((m, 4), dtype=np.intp)
        c[:, 0] = 2 * rows.i
        c[:, 1] = c[:, 0] + 1
        c[:, 2] = 2 * rows.j
        c[:, 3] = c[:, 2] + 1
        v = np.concatenate([rows.grad_i, rows.grad_j], axis=1)
        return r, c.ravel(), -v.ravel()
    two = np.arange(2)
    r = np.concatenate([np.repeat(np.arange(m), 2), np.repeat(np.flatnonzero(has_j), 2)])
    c = np.concatenate([(2 * rows.i[:, None] + two).ravel(),
                        (2 * rows.j[has_j][:, None] + two).ravel()])
    v = np.concatenate([-rows.grad_i.ravel(), -rows.grad_j[has_j].ravel()])
    return r, c, v


def _csc(r: np.ndarray, c: np.ndarray, v: np.ndarray, shape: tuple[int, int]) -> sps.csc_matrix:
    """CSC from COO triplets without duplicates, sorted here rather than by scipy."""
    order = np.lexsort((r, c))
    indptr = np.zeros(shape[1] + 1, dtype=np.int64)
    np.cumsum(np.bincount(c, minlength=shape[1]), out=indptr[1:])
    return sps.csc_matrix((v[order], r[order].astype(np.int64), indptr), shape=shape)


def _conic_entries(rows: BarrierRows, rhs: np.ndarray, n_robots: int,
                   max_speed: float | None,
                   entries: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list, int]:
    """COO triplets, ``b``, cones and row count of the conic constraint data."""
    m = len(rows)
    r, c, v = _coo_entries(rows) if entries is None else entries
    cones: list = [clarabel.NonnegativeConeT(m)] if m else []
    b = np.asarray(rhs, dtype=float)
    n_rows = m
    if max_speed is not None:
        k = np.arange(2 * n_robots)
        # Cone rows m + 3r + 1 and m + 3r + 2 carry -u_r so that s = [max_speed, u_r].
        r = np.concatenate([r, m + 3 * (k // 2) + 1 + k % 2])
        c = np.concatenate([c, k])
        v = np.concatenate([v, -np.ones(2 * n_robots)])
        cone_b = np.zeros(3 * n_robots)
        cone_b[::3] = max_speed
        b = np.concatenate([b, cone_b])
        cones.extend([clarabel.SecondOrderConeT(3)] * n_robots)
        n_rows += 3 * n_robots
    return r, c, v, b, cones, n_rows


def assemble(rows: BarrierRows, rhs: np.ndarray, n_robots: int, *,
             max_speed: float | None) -> tuple[sps.csc_matrix, np.ndarray, list]:
    """Sparse conic data ``(A, b, cones)`` with ``A u + s = b``, ``s`` in ``cones``.

    The CBF rows come first (nonnegative cone), then one ``[max_speed; u_i]`` cone per robot.
    """
    r, c, v, b, cones, n_rows = _conic_entries(rows, rhs, n_robots, max_speed)
    return _csc(r, c, v, (n_rows, 2 * n_robots)), b, cones


_P_CACHE: dict[int, sps.csc_matrix] = {}


def _objective_matrix(n_robots: int) -> sps.csc_matrix:
    """``P = 2 I`` (upper triangle, CSC) of the stacked objective, cached per size."""
    p = _P_CACHE.get(n_robots)
    if p is None:
        n2 = 2 * n_robots
        p = _P_CACHE[n_robots] = sps.csc_matrix(
            (np.full(n2, 2.0), np.arange(n2), np.arange(n2 + 1)), shape=(n2, n2))
    return p


_SETTINGS_CACHE: dict[tuple[float, int], clarabel.DefaultSettings] = {}


def _settings(tol: float, max_iter: int) -> clarabel.DefaultSettings:
    key = (tol, max_iter)
    s = _SETTINGS_CACHE.get(key)
    if s is None:
        s = clarabel.DefaultSettings()
        s.verbose = False
        s.tol_gap_abs = s.tol_gap_rel = s.tol_feas = tol
        s.max_iter = max_iter
        _SETTINGS_CACHE[key] = s
    return s


def solve_fast(rows: BarrierRows, rhs: np.ndarray, u_nominal: np.ndarray, *,
               max_speed: float | None, prune: bool = True, tol: float = 1e-9,
               max_iter: int = 100) -> QPSolution:
    """Solve the filter QP with Clarabel directly.

    When ``u_nominal`` already satisfies every row and cone it is the optimum (the projection
    of a feasible point is itself), so no solver is called and ``solver_status`` is
    ``"trivial"``.

    Parameters
    ----------
    rows, rhs
        CBF rows and their right-hand sides ``kappa``.
    u_nominal
        ``(N, 2)`` nominal input.
    max_speed
        Speed bound (an exact second-order cone per robot), or None.
    prune
        Drop rows that provably cannot bind before assembling.
    tol, max_iter
        Clarabel feasibility/gap tolerance and iteration limit.

    Examples
    --------
    >>> from apfcheck.cbf.barriers import pair_barriers
    >>> p = np.array([[0.0, 0.0], [0.2, 0.0]])
    >>> rows = pair_barriers(p, d_min=0.1)
    >>> sol = solve_fast(rows, rows.h, np.array([[1.0, 0.0], [-1.0, 0.0]]), max_speed=None)
    >>> sol.status, bool(np.allclose(sol.u, [[0.0375, 0.0], [-0.0375, 0.0]], atol=1e-12))
    ('optimal', True)
    """
    n = u_nominal.shape[0]
    m_full = len(rows)
    u_flat = u_nominal.reshape(-1)
    small = m_full <= SMALL_ROWS
    dense = None
    if small:
        # One dense A_lin serves every product below; at this size it beats fancy indexing.
        entries = _coo_entries(rows)
        dense = np.zeros((m_full, 2 * n))
        dense[entries[0], entries[1]] = entries[2]
        act = dense @ u_flat
    else:
        act = row_products(rows, u_nominal)
    speed_ok = max_speed is None or bool(
        (np.hypot(u_nominal[:, 0], u_nominal[:, 1]) <= max_speed).all())
    if speed_ok and bool((act <= rhs).all()):
        return QPSolution(u_nominal.copy(), "optimal", "trivial", m_full, 0, np.zeros(m_full), 0,
                          True)
    if small:
        # Small problems: keep every row so the sparsity pattern is fixed, and re-solve a
        # cached solver with new values; its set-up costs more than the solve here.
        keep = np.ones(m_full, dtype=bool)
        kept = rows
    else:
        keep = prune_rows(rows, rhs, u_nominal, max_speed=max_speed, nominal_products=act) \
            if prune else np.ones(m_full, dtype=bool)
        kept = rows.select(keep)
    iterations = 0
    # The polish needs only the active set, so a loose first solve usually suffices; if the
    # polish cannot verify its answer, solve again at the full tolerance.
    for attempt_tol in (max(tol, FIRST_TOL), tol) if FIRST_TOL > tol else (tol,):
        if small:
            sol = _solve_cached(rows, rhs, u_flat, n, max_speed, attempt_tol, max_iter, entries)
        else:
            a, b, cones = assemble(kept, rhs[keep], n, max_speed=max_speed)
            sol = clarabel.DefaultSolver(_objective_matrix(n), -2.0 * u_flat, a, b, cones,
                                         _settings(attempt_tol, max_iter)).solve()
        iterations += int(sol.iterations)
        raw = str(sol.status)
        u = np.asarray(sol.x, dtype=float).reshape(n, 2)
        duals = np.zeros(m_full)
        duals[keep] = np.asarray(sol.z, dtype=float)[: int(keep.sum())]
        status = status_name(raw)
        polished = False
        if status.startswith("optimal") and np.isfinite(u).all():
            better = polish(rows, rhs, u_nominal, u, max_speed=max_speed, dense=dense)
            if better is not None:
                u, duals, polished = better[0], better[1], True
                break
    return QPSolution(u, status, raw, m_full, int(m_full - keep.sum()), duals, iterations,
                      polished)


#: Problems with at most this many CBF rows are solved unpruned by a cached Clarabel solver.
SMALL_ROWS = 64
_SOLVER_CACHE: dict[tuple, tuple[clarabel.DefaultSolver, np.ndarray]] = {}
_SOLVER_CACHE_SIZE = 32


def _solve_cached(rows: BarrierRows, rhs: np.ndarray, u_flat: np.ndarray, n: int,
                  max_speed: float | None, tol: float, max_iter: int,
                  entries: tuple[np.ndarray, np.ndarray, np.ndarray]):
    """Solve through a Clarabel solver cached per row pattern, updating ``q``, ``A``, ``b``.

    Presolve is off in these solvers because a presolved problem refuses data updates; the
    equilibration computed at set-up is reused, which only rescales the same problem.
    """
    key = (n, rows.i.tobytes(), rows.j.tobytes(), max_speed is not None, tol, max_iter)
    r, c, v, b, cones, n_rows = _conic_entries(rows, rhs, n, max_speed, entries)
    got = _SOLVER_CACHE.get(key)
    if got is not None:
        solver, order = got
        solver.update(q=-2.0 * u_flat, A=v[order], b=b)
        return solver.solve()
    a = _csc(r, c, v, (n_rows, 2 * n))
    settings = clarabel.DefaultSettings()
    base = _settings(tol, max_iter)
    for name in ("verbose", "tol_gap_abs", "tol_gap_rel", "tol_feas", "max_iter"):
        setattr(settings, name, getattr(base, name))
    settings.presolve_enable = False
    solver = clarabel.DefaultSolver(_objective_matrix(n), -2.0 * u_flat, a, b, cones, settings)
    if solver.is_data_update_allowed():
        if len(_SOLVER_CACHE) >= _SOLVER_CACHE_SIZE:
            _SOLVER_CACHE.pop(next(iter(_SOLVER_CACHE)))
        # Same pattern next time, so the CSC order of the values is this permutation.
        _SOLVER_CACHE[key] = (solver, np.lexsort((r, c)))
    return solver.solve()


def row_products(rows: BarrierRows, u: np.ndarray) -> np.ndarray:
    """``A_lin u`` for ``u`` of shape ``(N, 2)``: one value per row."""
    gi, ui = rows.grad_i, u[rows.i]
    out = -(gi[:, 0] * ui[:, 0] + gi[:, 1] * ui[:, 1])
    has_j = rows.j >= 0
    if has_j.all():
        gj, uj = rows.grad_j, u[rows.j]
        out -= gj[:, 0] * uj[:, 0] + gj[:, 1] * uj[:, 1]
    elif has_j.any():
        gj, uj = rows.grad_j[has_j], u[rows.j[has_j]]
        out[has_j] -= gj[:, 0] * uj[:, 0] + gj[:, 1] * uj[:, 1]
    return out


#: Above this many KKT unknowns the polish switches from dense LAPACK to sparse SuperLU.
DENSE_KKT_LIMIT = 600


def _row_matrix(rows: BarrierRows, n_robots: int, *, dense: bool) -> np.ndarray | sps.csr_matrix:
    """``A_lin`` of ``rows`` as a dense array or a CSR matrix of shape ``(m, 2N)``."""
    r, c, v = _coo_entries(rows)
    if dense:
        out = np.zeros((len(rows), 2 * n_robots))
        out[r, c] = v
        return out
    return sps.csr_matrix((v, (r, c)), shape=(len(rows), 2 * n_robots))


#: Feasibility and multiplier-sign tolerances of a verified polish.
POLISH_FEAS_TOL = 1e-10
POLISH_DUAL_TOL = 1e-10


def polish(rows: BarrierRows, rhs: np.ndarray, u_nominal: np.ndarray, u0: np.ndarray, *,
           max_speed: float | None, guess_tol: float = 1e-6, rounds: int = 4,
           dense: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """Exact optimum from an approximate one, by a verified active-set Newton solve.

    Parameters
    ----------
    rows, rhs
        All CBF rows (pruned ones included) and their right-hand sides.
    u_nominal
        ``(N, 2)`` nominal input.
    u0
        ``(N, 2)`` approximate optimum (an interior-point answer).
    max_speed
        Speed bound, or None.
    guess_tol
        A row or cone whose slack is below this (relative) is guessed active.
    rounds
        Active-set corrections tried before giving up.
    dense
        ``A_lin`` as a dense ``(m, 2N)`` array, when the caller has built it (small problems).

    Returns
    -------
    (u, duals) or None
        The verified optimum and the row multipliers, or None when verification failed.

    Examples
    --------
    >>> from apfcheck.cbf.barriers import pair_barriers
    >>> p = np.array([[0.0, 0.0], [0.2, 0.0]])
    >>> rows = pair_barriers(p, d_min=0.1)
    >>> u, duals = polish(rows, rows.h, np.array([[1.0, 0.0], [-1.0, 0.0]]),
    ...                   np.array([[0.0375001, 0.0], [-0.0375, 0.0]]), max_speed=None)
    >>> bool(np.allclose(u, [[0.0375, 0.0], [-0.0375, 0.0]], rtol=0, atol=1e-12))
    True
    >>> bool(np.allclose(duals, [4.8125]))
    True
    """
    m = len(rows)
    scale = 1.0 + np.abs(rhs)
    def products(u: np.ndarray) -> np.ndarray:
        return dense @ u.reshape(-1) if dense is not None else row_products(rows, u)

    slack = rhs - products(u0)
    lin = np.flatnonzero(slack <= guess_tol * scale)
    cones = np.zeros(0, dtype=np.intp)
    if max_speed is not None:
        norms = np.hypot(u0[:, 0], u0[:, 1])
        cones = np.flatnonzero(max_speed - norms <= guess_tol * max_speed)
    for _ in range(rounds):
        if len(cones):
            got = _newton_kkt(rows.select(lin), rhs[lin], u_nominal, u0, cones, max_speed)
        else:
            got = _equality_qp(rows, lin, rhs, u_nominal, dense)
        if got is None:
            return None
        u, lam, mu = got
        viol = products(u) - rhs
        bad_rows = np.flatnonzero(viol > POLISH_FEAS_TOL * scale)
        bad_cones = np.zeros(0, dtype=np.intp)
        if max_speed is not None:
            bad_cones = np.flatnonzero(np.hypot(u[:, 0], u[:, 1]) - max_speed
                                       > POLISH_FEAS_TOL * max_speed)
        neg_rows = lam < -POLISH_DUAL_TOL
        neg_cones = mu < -POLISH_DUAL_TOL
        if not (len(bad_rows) or len(bad_cones) or neg_rows.any() or neg_cones.any()):
            duals = np.zeros(m)
            duals[lin] = np.maximum(lam, 0.0)
            return u, duals
        # Primal-dual active-set correction: release negative multipliers, add violations.
        lin = np.union1d(lin[~neg_rows], bad_rows)
        cones = np.union1d(cones[~neg_cones], bad_cones)
        u0 = u
    return None


def _equality_qp(rows: BarrierRows, lin: np.ndarray, rhs: np.ndarray, u_nominal: np.ndarray,
                 dense: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Projection of ``u_nom`` onto ``{A_L u = b_L}`` for the rows ``lin``, by the normal equations.

    ``u = u_nom - A_L^T lam / 2`` with ``(A_L A_L^T) lam = 2 (A_L u_nom - b_L)``; returns None
    when ``A_L`` has dependent rows or the equations are not met to 1e-12.
    """
    n2 = u_nominal.size
    x_nom = u_nominal.reshape(-1)
    if not len(lin):
        return u_nominal.copy(), np.zeros(0), np.zeros(0)
    if dense is not None:
        a = dense[lin]
    else:
        a = np.zeros((len(lin), n2))
        gi, gj, i, j = rows.grad_i[lin], rows.grad_j[lin], rows.i[lin], rows.j[lin]
        r = np.arange(len(lin))
        a[r, 2 * i] = -gi[:, 0]
        a[r, 2 * i + 1] = -gi[:, 1]
        has_j = j >= 0
        a[r[has_j], 2 * j[has_j]] = -gj[has_j, 0]
        a[r[has_j], 2 * j[has_j] + 1] = -gj[has_j, 1]
    b = rhs[lin]
    try:
        lam = np.linalg.solve(a @ a.T, 2.0 * (a @ x_nom - b))
    except np.linalg.LinAlgError:
        return None
    x = x_nom - 0.5 * (a.T @ lam)
    if not (np.abs(a @ x - b) <= 1e-12 * (1.0 + np.abs(b))).all():
        return None
    return x.reshape(-1, 2), lam, np.zeros(0)


def _newton_kkt(rows: BarrierRows, b: np.ndarray, u_nominal: np.ndarray, u0: np.ndarray,
                cones: np.ndarray, max_speed: float | None,
                iterations: int = 8) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Newton's method on the KKT equations with rows ``A u = b`` and cones ``||u_k|| = s``.

    The cone constraints are written ``||u_k||^2 - s^2 = 0`` so that the system is smooth;
    without cones the system is linear and one step solves it.  Returns None when the KKT
    matrix is singular (active constraints linearly dependent) or Newton does not converge.
    """
    n2 = u0.size
    m, c = len(rows), len(cones)
    size = n2 + m + c
    dense = size <= DENSE_KKT_LIMIT
    a = _row_matrix(rows, n2 // 2, dense=dense)
    x = u0.reshape(-1).copy()
    lam = np.zeros(m)
    mu = np.zeros(c)
    u_nom = u_nominal.reshape(-1)
    cols = np.stack([2 * cones, 2 * cones + 1], axis=1).ravel()
    crow = np.repeat(np.arange(c), 2)
    s2 = (max_speed or 0.0) ** 2
    for _ in range(iterations):
        uc = x[cols]
        if dense:
            g = np.zeros((c, n2))
            g[crow, cols] = 2.0 * uc
        else:
            g = sps.csr_matrix((2.0 * uc, (crow, cols)), shape=(c, n2))
        uc2 = uc.reshape(-1, 2)
        res = np.concatenate([2.0 * (x - u_nom) + a.T @ lam + g.T @ mu, a @ x - b,
                              np.einsum("ij,ij->i", uc2, uc2) - s2])
        if np.max(np.abs(res), initial=0.0) < 1e-13:
            return x.reshape(-1, 2), lam, mu
        hdiag = np.full(n2, 2.0)
        hdiag[cols] += 2.0 * np.repeat(mu, 2)
        with np.errstate(all="ignore"):
            if dense:
                kkt = np.zeros((size, size))
                kkt[np.arange(n2), np.arange(n2)] = hdiag
                kkt[:n2, n2:n2 + m] = a.T
                kkt[n2:n2 + m, :n2] = a
                kkt[:n2, n2 + m:] = g.T
                kkt[n2 + m:, :n2] = g
                try:
                    step = np.linalg.solve(kkt, -res)
                except np.linalg.LinAlgError:
                    return None
            else:
                kkt = sps.bmat([[sps.diags(hdiag), a.T, g.T], [a, None, None],
                                [g, None, None]], format="csc")
                try:
                    step = spla.spsolve(kkt, -res)
                except RuntimeError:  # SuperLU reports an exactly singular matrix this way
                    return None
        if not np.all(np.isfinite(step)):
            return None
        x += step[:n2]
        lam += step[n2:n2 + m]
        mu += step[n2 + m:]
    return None
