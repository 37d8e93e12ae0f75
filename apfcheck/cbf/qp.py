"""The filter QP synthesised with cvxpy: built once per problem shape (DPP), re-solved with
Clarabel.

This module owns the cvxpy formulation, which is the readable reference the fast path in
:mod:`apfcheck.cbf.fast` must agree with to 1e-6.  It keeps every row (no pruning) and never
takes a shortcut; like the fast path it ends with the verified active-set
:func:`~apfcheck.cbf.fast.polish`, so both report the exact optimum when it verifies.
Positions enter only through Parameters (barrier gradients and class-K values), so a cached
problem is re-solved by updating values, without recompiling.
"""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from apfcheck.cbf.barriers import KIND_PAIR, BarrierRows
from apfcheck.cbf.fast import QPSolution, polish, status_name

__all__ = ["CvxpyFilterQP", "clear_cache", "solve_cvxpy"]

_CVXPY_STATUS = {
    cp.OPTIMAL: "Solved",
    cp.OPTIMAL_INACCURATE: "AlmostSolved",
    cp.INFEASIBLE: "PrimalInfeasible",
    cp.INFEASIBLE_INACCURATE: "AlmostPrimalInfeasible",
}


@dataclass(frozen=True)
class _Shape:
    n_robots: int
    n_pair: int
    single_robot: bytes  # robot index of each single-robot row, as int64 bytes
    speed: bool


class CvxpyFilterQP:
    """One DPP problem for a fixed shape; :meth:`solve` only updates Parameter values.

    Parameters
    ----------
    n_robots
        Number of robots ``N``.
    single_robot
        ``(n_single,)`` robot index of each single-robot row (obstacles, boundaries and, when
        decentralised, the halves of the pair rows); part of the problem's shape.
    coupled
        Whether the ``N (N - 1) / 2`` coupled pair rows are present (centralised filter).
    speed
        Whether the per-robot speed cone ``||u_i|| <= max_speed`` is present.

    Examples
    --------
    >>> from apfcheck.cbf.barriers import pair_barriers
    >>> p = np.array([[0.0, 0.0], [0.2, 0.0]])
    >>> rows = pair_barriers(p, d_min=0.1)
    >>> qp = CvxpyFilterQP(2, np.zeros(0, dtype=int), coupled=True, speed=False)
    >>> sol = qp.solve(rows, rows.h, np.array([[1.0, 0.0], [-1.0, 0.0]]), max_speed=None)
    >>> bool(np.allclose(sol.u, [[0.0375, 0.0], [-0.0375, 0.0]], atol=1e-12))
    True
    """

    def __init__(self, n_robots: int, single_robot: np.ndarray, *, coupled: bool,
                 speed: bool) -> None:
        n_pair = n_robots * (n_robots - 1) // 2 if coupled else 0
        single_robot = np.asarray(single_robot, dtype=np.int64)
        n_single = int(single_robot.shape[0])
        self.shape = _Shape(n_robots, n_pair, single_robot.tobytes(), speed)
        self.n_single = n_single
        self.u = cp.Variable((n_robots, 2), name="u")
        self.u_nominal = cp.Parameter((n_robots, 2), name="u_nominal")
        constraints = []
        if n_pair:
            i, j = np.triu_indices(n_robots, k=1)
            self.pair_i, self.pair_j = i, j
            self.pair_grad = cp.Parameter((n_pair, 2), name="pair_grad")  # dh/dp_i
            self.pair_rhs = cp.Parameter(n_pair, name="pair_rhs")
            # grad_j = -grad_i for h_ij, so the row is -grad_i^T (u_i - u_j) <= kappa.
            diff = self.u[i, :] - self.u[j, :]
            constraints.append(
                -cp.sum(cp.multiply(self.pair_grad, diff), axis=1) <= self.pair_rhs)
        if n_single:
            self.single_grad = cp.Parameter((n_single, 2), name="single_grad")
            self.single_rhs = cp.Parameter(n_single, name="single_rhs")
            picked = self.u[single_robot, :]
            constraints.append(
                -cp.sum(cp.multiply(self.single_grad, picked), axis=1) <= self.single_rhs)
        if speed:
            self.max_speed = cp.Parameter(nonneg=True, name="max_speed")
            constraints.append(cp.norm(self.u, 2, axis=1) <= self.max_speed)
        self.problem = cp.Problem(cp.Minimize(cp.sum_squares(self.u - self.u_nominal)),
                                  constraints)
        if not self.problem.is_dpp():  # pragma: no cover - a formulation bug, not user input
            raise AssertionError("filter QP is not DPP")

    def solve(self, rows: BarrierRows, rhs: np.ndarray, u_nominal: np.ndarray, *,
              max_speed: float | None, tol: float = 1e-9) -> QPSolution:
        """Set the Parameters from ``rows``/``rhs``/``u_nominal`` and solve with Clarabel."""
        s = self.shape
        self.u_nominal.value = u_nominal
        pair = rows.kind == KIND_PAIR
        pair = pair & (rows.j >= 0)
        order = np.flatnonzero(pair)
        single = np.flatnonzero(~pair)
        if s.n_pair:
            # Rows come from pair_barriers in triu order, which the Parameters assume.
            self.pair_grad.value = rows.grad_i[order]
            self.pair_rhs.value = rhs[order]
        if self.n_single:
            self.single_grad.value = rows.grad_i[single]
            self.single_rhs.value = rhs[single]
        if s.speed:
            self.max_speed.value = float(max_speed)
        try:
            self.problem.solve(solver=cp.CLARABEL, tol_gap_abs=tol, tol_gap_rel=tol,
                               tol_feas=tol, max_iter=100)
            raw = _CVXPY_STATUS.get(self.problem.status, str(self.problem.status))
        except cp.error.SolverError as exc:
            raw = f"SolverError: {exc}"
        u = self.u.value if self.u.value is not None else np.full((s.n_robots, 2), np.nan)
        duals = np.zeros(len(rows))
        cons = self.problem.constraints
        k = 0
        if s.n_pair:
            if cons[k].dual_value is not None:
                duals[order] = cons[k].dual_value
            k += 1
        if self.n_single and cons[k].dual_value is not None:
            duals[single] = cons[k].dual_value
        stats = self.problem.solver_stats
        iters = int(stats.num_iters or 0) if stats is not None else 0
        u = np.array(u, dtype=float)
        status = status_name(raw)
        polished = False
        if status.startswith("optimal") and np.all(np.isfinite(u)):
            better = polish(rows, rhs, u_nominal, u, max_speed=max_speed)
            if better is not None:
                u, duals, polished = better[0], better[1], True
        return QPSolution(u, status, raw, len(rows), 0, duals, iters, polished)


_CACHE: dict[_Shape, CvxpyFilterQP] = {}


def clear_cache() -> None:
    """Forget every cached cvxpy problem (they are rebuilt on the next call)."""
    _CACHE.clear()


def solve_cvxpy(rows: BarrierRows, rhs: np.ndarray, u_nominal: np.ndarray, *,
                max_speed: float | None, tol: float = 1e-9) -> QPSolution:
    """Solve the filter QP through the cached DPP problem of this shape.

    ``rows`` must hold the pair rows of :func:`~apfcheck.cbf.barriers.pair_barriers` (all of
    them, triu order) or none, plus any single-robot rows.
    """
    n = u_nominal.shape[0]
    coupled = int(np.count_nonzero(rows.j >= 0))
    if coupled and coupled != n * (n - 1) // 2:
        raise AssertionError("the cvxpy path expects every pair row or none")
    single_robot = rows.i[rows.j < 0].astype(np.int64)
    key = _Shape(n, coupled, single_robot.tobytes(), max_speed is not None)
    qp = _CACHE.get(key)
    if qp is None:
        qp = _CACHE[key] = CvxpyFilterQP(n, single_robot, coupled=bool(coupled),
                                         speed=max_speed is not None)
    return qp.solve(rows, rhs, u_nominal, max_speed=max_speed, tol=tol)
