"""Joint-space equilibria of the N-robot potential (robot-robot repulsion), NOT certified.

A CasADi/IPOPT multistart minimises ``|grad U|^2 / 2`` over the robots' positions in the arena;
every solution with a vanishing gradient is re-validated robot by robot with the independent
mpmath implementation (robot i's gradient of the joint potential is the single-robot
gradient with the other robots parked). These points are found, not proved complete: results
say so in ``certified=False`` and in ``note``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import mpmath
import numpy as np

from apfcheck.errors import InvalidArgument, SolverFailure
from apfcheck.potential import JointPotentialModel
from apfcheck.potential.reference import reference_gradient

__all__ = ["JointEquilibrium", "joint_equilibria"]

NOTE = ("found by an IPOPT multistart on |grad U|^2, re-validated in mpmath; not certified: "
        "other joint equilibria may exist")


@dataclass(frozen=True)
class JointEquilibrium:
    """One equilibrium of the joint potential: ``positions`` (N, 2) as tuples."""

    positions: tuple[tuple[float, float], ...]
    goals: tuple[tuple[float, float], ...]
    U: float
    grad_norm: float
    hessian_eigenvalues: tuple[float, ...]
    type: str
    revalidated: bool
    revalidation: str
    certified: bool = False
    note: str = NOTE

    def to_json_dict(self) -> dict:
        """Plain JSON form."""
        return {"positions": [list(p) for p in self.positions],
                "goals": [list(g) for g in self.goals], "U": self.U,
                "grad_norm": self.grad_norm,
                "hessian_eigenvalues": list(self.hessian_eigenvalues), "type": self.type,
                "certified": False, "revalidated": self.revalidated,
                "revalidation": self.revalidation, "note": self.note}


def _classify(eig: np.ndarray, scale: float) -> str:
    tol = 1e-6 * max(scale, 1.0)
    if np.any(np.abs(eig) <= tol):
        return "degenerate"
    if np.all(eig > 0):
        return "minimum"
    if np.all(eig < 0):
        return "maximum"
    return "saddle"


def _revalidate(scenario, q: np.ndarray, goals: np.ndarray) -> tuple[bool, str]:
    norms = []
    for i in range(len(q)):
        others = [tuple(q[j]) for j in range(len(q)) if j != i]
        gx, gy = reference_gradient(scenario, tuple(q[i]), tuple(goals[i]), parked=others)
        norms.append(float(mpmath.sqrt(gx * gx + gy * gy)))
    ok = all(math.isfinite(v) and v < 1e-6 for v in norms)
    return ok, ("per-robot |grad U|_mpmath (others parked): "
                + ", ".join(f"{v:.2e}" for v in norms))


def joint_equilibria(scenario, goals: Sequence[Sequence[float]], *, n_starts: int = 16,
                     seed: int = 0, tol: float = 1e-9) -> tuple[JointEquilibrium, ...]:
    """Equilibria of the N-robot potential for per-robot ``goals`` (N = len(goals)).

    Parameters
    ----------
    scenario
        A validated scenario; its static repellers and ``potential.robots_repel`` apply.
    goals
        One ``(x, y)`` goal per robot; robots may share a goal.
    n_starts
        Number of IPOPT starts, drawn uniformly in the arena from ``seed``.
    tol
        A solution counts when ``|grad U| <= tol * (1 + |H|)``.

    Raises
    ------
    InvalidArgument
        On malformed goals or budgets.
    SolverFailure
        If no start converged at all.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> eqs = joint_equilibria(load_scenario("paper"), [(0.6, 0.6), (0.6, 0.6)], n_starts=4)
    >>> all(not e.certified and e.revalidated for e in eqs) and len(eqs) >= 1
    True
    """
    g = np.asarray(goals, dtype=float)
    if g.ndim != 2 or g.shape[1] != 2 or len(g) < 1 or not np.all(np.isfinite(g)):
        raise InvalidArgument(f"goals must be a list of (x, y), got goals={goals!r}")
    if not isinstance(n_starts, int) or n_starts < 1:
        raise InvalidArgument(f"n_starts must be a positive int, got n_starts={n_starts!r}")
    n = len(g)
    jm = JointPotentialModel.from_scenario(scenario, n_robots=n)
    cas = jm.casadi
    X = ca.SX.sym("q", 2 * n)
    G = ca.DM(g.reshape(-1))
    grad = cas.gradient_fn(X, G)
    nlp = {"x": X, "f": 0.5 * ca.sumsqr(grad)}
    solver = ca.nlpsol("joint_eq", "ipopt", nlp, {
        "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
        "ipopt.tol": 1e-14, "ipopt.max_iter": 300})
    xmin, xmax, ymin, ymax = scenario.arena.bounds
    lbx = [xmin, ymin] * n
    ubx = [xmax, ymax] * n
    rng = np.random.default_rng(seed)
    found: list[JointEquilibrium] = []
    converged = 0
    f = jm.numpy
    for _ in range(n_starts):
        x0 = np.column_stack([rng.uniform(xmin, xmax, n), rng.uniform(ymin, ymax, n)])
        # Half the starts cluster around the goals, where shared-goal equilibria live.
        if _ % 2 == 1:
            x0 = g + rng.normal(scale=0.1, size=g.shape)
            x0 = np.clip(x0, [xmin, ymin], [xmax, ymax])
        try:
            sol = solver(x0=x0.reshape(-1), lbx=lbx, ubx=ubx)
        except RuntimeError:
            continue
        q = np.asarray(sol["x"]).reshape(n, 2)
        gr = f.gradient(q, g)
        h = f.hessian(q, g)
        gn = float(np.linalg.norm(gr))
        hn = float(np.abs(h).max()) if np.all(np.isfinite(h)) else math.inf
        if not (math.isfinite(gn) and gn <= tol * (1 + hn)):
            continue
        converged += 1
        if any(np.max(np.abs(np.asarray(e.positions) - q)) < 1e-6 for e in found):
            continue
        eig = np.linalg.eigvalsh(0.5 * (h + h.T))
        ok, detail = _revalidate(scenario, q, g)
        found.append(JointEquilibrium(tuple(map(tuple, q.tolist())), tuple(map(tuple, g.tolist())),
                                      float(f.value(q, g)), gn, tuple(eig.tolist()),
                                      _classify(eig, hn), ok, detail))
    if converged == 0:
        raise SolverFailure("ipopt", f"no start of {n_starts} reached |grad U| <= {tol:g}")
    return tuple(found)
