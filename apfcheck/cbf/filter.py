"""The public safety filter: argument validation, row construction, solve, status and fallback.

This module owns :func:`safety_filter`, the one entry point other tools call, and the frozen
result it returns.  The QP itself is solved by :mod:`apfcheck.cbf.fast` (default) or
:mod:`apfcheck.cbf.qp` (the cvxpy reference); barrier rows come from
:mod:`apfcheck.cbf.barriers`.

Fallback policy (never silent).  A solve is accepted when its status is ``optimal``, or when
it is ``optimal_inaccurate`` and the returned input violates no row or cone by more than
:data:`ACCEPT_TOL`.  Otherwise (infeasible, iteration limit, numerical failure, or an
inaccurate answer that violates a constraint) every robot is stopped, ``u = 0``, the result's
``status`` is ``"fallback"`` and an event records the solver status.  Stopping is the choice
because ``u = 0`` satisfies every row wherever ``h >= 0`` and never makes any ``h`` decrease.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from apfcheck.cbf.barriers import (
    BarrierRows,
    boundary_barriers,
    class_k,
    concat_rows,
    obstacle_barriers,
    pair_barriers,
    split_pairs,
)
from apfcheck.cbf.fast import QPSolution, row_products, solve_fast
from apfcheck.errors import InvalidArgument
from apfcheck.numerics import row_norms

__all__ = [
    "ACCEPT_TOL",
    "FORMS",
    "ROBOTARIUM_GAMMA",
    "ROBOTARIUM_MAGNITUDE_LIMIT",
    "ROBOTARIUM_SAFETY_RADIUS",
    "SOLVERS",
    "VARIANTS",
    "FilterEvent",
    "SafetyFilterResult",
    "build_rows",
    "checked_array",
    "checked_choice",
    "checked_positive",
    "clip_norm",
    "constraint_violation",
    "safety_filter",
]

#: Largest row or cone violation with which an ``optimal_inaccurate`` answer is still used.
ACCEPT_TOL = 1e-6
#: Robotarium defaults (``create_single_integrator_barrier_certificate``).
ROBOTARIUM_GAMMA = 100.0
ROBOTARIUM_SAFETY_RADIUS = 0.17
ROBOTARIUM_MAGNITUDE_LIMIT = 0.2

FORMS = ("linear", "robotarium")
VARIANTS = ("centralised", "decentralised", "per-robot")
SOLVERS = ("fast", "cvxpy")


@dataclass(frozen=True)
class FilterEvent:
    """Something a caller must be able to see: a fallback, an inaccurate solve, an unsafe state.

    Parameters
    ----------
    kind
        ``"fallback"``, ``"inaccurate"`` or ``"unsafe_state"``.
    detail
        One line with the numbers behind it.
    """

    kind: str
    detail: str


@dataclass(frozen=True)
class SafetyFilterResult:
    """Outcome of one call of :func:`safety_filter`.

    Parameters
    ----------
    u
        ``(N, 2)`` filtered input that the robots should apply (read-only).
    status
        ``"optimal"``, ``"optimal_inaccurate"`` (accepted, see the module docstring) or
        ``"fallback"`` (robots stopped).
    solver_status
        The solver's own status (``"trivial"`` when the nominal input was already feasible).
    events
        Every :class:`FilterEvent` of this call.
    u_nominal
        ``(N, 2)`` nominal input the QP used (after the Robotarium clipping, if any).
    rows, rhs
        The CBF rows ``-grad_i^T u_i - grad_j^T u_j <= rhs`` of the full QP.
    duals
        ``(len(rows),)`` multipliers of the rows (0 for pruned rows and for fallbacks).
    max_speed
        Speed bound of the QP, or None.
    h_min
        Smallest barrier value at the input positions (``inf`` when there are no rows).
    max_violation
        Largest violation of a row or cone by ``u`` (0 when all hold).
    n_pruned, iterations
        Rows dropped by exact pruning; interior-point iterations.
    polished
        Whether the answer is the verified exact KKT point (see :func:`apfcheck.cbf.fast.polish`);
        when False it is the solver's own answer, accurate to its tolerance.
    """

    u: np.ndarray
    status: str
    solver_status: str
    events: tuple[FilterEvent, ...]
    u_nominal: np.ndarray
    rows: BarrierRows
    rhs: np.ndarray
    duals: np.ndarray
    max_speed: float | None
    h_min: float
    max_violation: float
    n_pruned: int
    iterations: int
    polished: bool

    @property
    def fallback(self) -> bool:
        """Whether the robots were stopped because no acceptable solution was found."""
        return self.status == "fallback"


def checked_array(name: str, value: object, shape: tuple[int | None, ...]) -> np.ndarray:
    """``value`` as a finite float array of ``shape`` (``None``: any length on that axis).

    Examples
    --------
    >>> checked_array("goals", [[0, 1]], (None, 2)).shape
    (1, 2)
    >>> checked_array("goals", [0, 1], (None, 2))
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: goals must have shape (n, 2), got shape (2,)
    """
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidArgument(f"{name} must be a numeric array, got {name}={value!r}") from None
    ok = a.ndim == len(shape) and all(s is None or a.shape[k] == s for k, s in enumerate(shape))
    if not ok:
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise InvalidArgument(f"{name} must have shape {want}, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise InvalidArgument(f"{name} must be finite, got {name}={value!r}")
    return a


def checked_positive(name: str, value: object) -> float:
    """``value`` as a float, refused unless it is a positive finite number (not a bool).

    Examples
    --------
    >>> checked_positive("dt", 1)
    1.0
    >>> checked_positive("dt", float("nan"))
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: dt must be a positive finite number, got dt=nan
    """
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer) \
            or not math.isfinite(float(value)) or float(value) <= 0:
        raise InvalidArgument(f"{name} must be a positive finite number, got {name}={value!r}")
    return float(value)


def checked_choice(name: str, value: object, options: Sequence[str]) -> str:
    """``value``, refused unless it is one of ``options``.

    Examples
    --------
    >>> checked_choice("form", "linear", ("linear", "robotarium"))
    'linear'
    """
    if value not in options:
        raise InvalidArgument(
            f"{name} must be one of {', '.join(map(repr, options))}, got {name}={value!r}")
    return str(value)


def clip_norm(u: np.ndarray, limit: float) -> np.ndarray:
    """Scale each row of ``u`` (shape ``(N, 2)``) down to norm ``limit`` when it is larger.

    Examples
    --------
    >>> bool(np.allclose(clip_norm(np.array([[3.0, 4.0], [0.1, 0.0]]), 1.0),
    ...                  [[0.6, 0.8], [0.1, 0.0]]))
    True
    """
    norms = row_norms(u)  # overflow-safe: a huge u is scaled down, not zeroed
    over = norms > limit
    out = np.array(u, dtype=float)
    if over.any():
        out[over] *= (limit / norms[over])[:, None]
    return out


def build_rows(positions: np.ndarray, *, d_min: float, obstacles: np.ndarray | None,
               bounds: np.ndarray | None) -> BarrierRows:
    """Every CBF row of the centralised filter: pairs, then obstacles, then boundaries."""
    parts = [pair_barriers(positions, d_min=d_min)]
    if obstacles is not None and len(obstacles):
        parts.append(obstacle_barriers(positions, obstacles))
    if bounds is not None:
        parts.append(boundary_barriers(positions, bounds))
    return concat_rows(parts)


def constraint_violation(rows: BarrierRows, rhs: np.ndarray, u: np.ndarray,
                         max_speed: float | None) -> float:
    """Largest amount by which ``u`` (shape ``(N, 2)``) violates a row or a speed cone."""
    lhs = row_products(rows, u)
    worst = float(np.max(lhs - rhs, initial=0.0))
    if max_speed is not None:
        worst = max(worst, float(np.max(np.hypot(u[:, 0], u[:, 1]) - max_speed, initial=0.0)))
    return max(worst, 0.0)


def safety_filter(
    positions: object,
    u_nominal: object,
    *,
    d_min: float | None = None,
    alpha: float | None = None,
    max_speed: float | None = None,
    obstacles: object = None,
    bounds: object = None,
    form: str = "linear",
    variant: str = "centralised",
    solver: str = "fast",
    prune: bool = True,
) -> SafetyFilterResult:
    """Filter nominal single-integrator inputs through the CBF quadratic program of §2.6.

    Solves ``min sum_i ||u_i - u_nom_i||^2`` subject to ``grad h^T u + kappa(h) >= 0`` for every
    robot pair (``h = ||p_i - p_j||^2 - d_min^2``), every robot-obstacle pair
    (``h = ||p_i - c||^2 - r_safe^2``, obstacles fixed) and every arena side, and
    ``||u_i|| <= max_speed`` as an exact second-order cone when given.

    Parameters
    ----------
    positions, u_nominal
        ``(N, 2)`` robot positions and nominal inputs.
    d_min
        Minimum centre distance between robots.  Required for ``form="linear"``; for
        ``form="robotarium"`` it defaults to the safety radius 0.17.
    alpha
        Gain of the class-K function: ``kappa(h) = alpha h`` (linear) or ``alpha h^3``
        (robotarium, where it is gamma and defaults to 100).
    max_speed
        Per-robot speed bound inside the QP, or None for none (the Robotarium has none).
    obstacles
        ``(M, 3)`` rows of ``x, y, r_safe``, or None.
    bounds
        ``(4,)`` arena ``xmin, xmax, ymin, ymax`` the robot centres must stay in, or None.
    form
        ``"linear"`` (the paper) or ``"robotarium"`` (gamma h^3; the nominal input is first
        clipped to norm 0.2 per robot, as the Robotarium does).
    variant
        ``"centralised"`` (one QP, coupled pair rows), ``"decentralised"`` (each robot
        solves its own QP over ``u_i`` and takes half of every pair condition) or
        ``"per-robot"`` (§2.6 literally: each robot solves its own QP over ``u_i`` with the
        full ``grad_i h^T u_i + kappa(h) >= 0`` for every other robot, so a pair's two rows add
        up to twice the centralised decay rate).  Separate QPs are solved together as one
        block-diagonal problem, which gives the same answer.
    solver
        ``"fast"`` (direct Clarabel, pruning) or ``"cvxpy"`` (the DPP reference, all rows).
    prune
        Let the fast path drop rows that provably cannot bind.

    Returns
    -------
    SafetyFilterResult

    Raises
    ------
    InvalidArgument
        If an argument has the wrong shape, type or range.

    Examples
    --------
    >>> p = np.array([[0.0, 0.0], [0.2, 0.0]])
    >>> r = safety_filter(p, np.array([[1.0, 0.0], [-1.0, 0.0]]), d_min=0.1, alpha=1.0)
    >>> r.status, bool(np.allclose(r.u, [[0.0375, 0.0], [-0.0375, 0.0]], atol=1e-12))
    ('optimal', True)
    >>> safety_filter(p, np.zeros((2, 2)), d_min=-1.0, alpha=1.0)
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: d_min must be a positive finite number, got d_min=-1.0
    """
    form = checked_choice("form", form, FORMS)
    variant = checked_choice("variant", variant, VARIANTS)
    solver = checked_choice("solver", solver, SOLVERS)
    p, u_nom = _checked_points(positions, u_nominal)
    d_min, alpha, max_speed = _checked_gains(form, d_min, alpha, max_speed)
    obs, bnd = _checked_geometry(obstacles, bounds)
    if not isinstance(prune, bool):
        raise InvalidArgument(f"prune must be a bool, got prune={prune!r}")
    if form == "robotarium":
        u_nom = clip_norm(u_nom, ROBOTARIUM_MAGNITUDE_LIMIT)
    rows, rhs = _posed_rows(p, d_min=d_min, alpha=alpha, obstacles=obs, bounds=bnd, form=form,
                            variant=variant)
    return _solved(rows, rhs, u_nom, solver=solver, max_speed=max_speed, prune=prune)


def _checked_points(positions: object, u_nominal: object) -> tuple[np.ndarray, np.ndarray]:
    """Positions ``(N, 2)``, at least one robot, and nominal inputs of the same shape."""
    p = checked_array("positions", positions, (None, 2))
    n = p.shape[0]
    if n < 1:
        raise InvalidArgument(f"positions must hold at least one robot, got shape {p.shape}")
    return p, checked_array("u_nominal", u_nominal, (n, 2))


def _checked_gains(form: str, d_min: object, alpha: object, max_speed: object
                   ) -> tuple[float, float, float | None]:
    """``d_min``, ``alpha`` and ``max_speed`` checked, with the Robotarium's defaults for
    ``form="robotarium"``."""
    if form == "robotarium":
        d_min = ROBOTARIUM_SAFETY_RADIUS if d_min is None else d_min
        alpha = ROBOTARIUM_GAMMA if alpha is None else alpha
    d_min = checked_positive("d_min", d_min)
    alpha = checked_positive("alpha", alpha)
    if max_speed is not None:
        max_speed = checked_positive("max_speed", max_speed)
    return d_min, alpha, max_speed


def _checked_geometry(obstacles: object, bounds: object
                      ) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The obstacles ``(M, 3)`` with positive radii and the bounds ``(4,)`` with
    ``xmin < xmax``, ``ymin < ymax`` (each None when not given)."""
    obs = None
    if obstacles is not None:
        obs = checked_array("obstacles", obstacles, (None, 3))
        if np.any(obs[:, 2] <= 0):
            raise InvalidArgument(f"obstacles r_safe (column 2) must be positive, got "
                                  f"obstacles={obs.tolist()!r}")
    bnd = None
    if bounds is not None:
        bnd = checked_array("bounds", bounds, (4,))
        if not (bnd[0] < bnd[1] and bnd[2] < bnd[3]):
            raise InvalidArgument(f"bounds must be xmin < xmax, ymin < ymax, got "
                                  f"bounds={bnd.tolist()!r}")
    return obs, bnd


def _posed_rows(positions: np.ndarray, *, d_min: float, alpha: float,
                obstacles: np.ndarray | None, bounds: np.ndarray | None, form: str,
                variant: str) -> tuple[BarrierRows, np.ndarray]:
    """The rows of the QP ``variant`` poses and their right-hand sides ``kappa(h)``.

    The decentralised and per-robot variants give each robot of a pair a row of its own
    (:func:`~apfcheck.cbf.barriers.split_pairs`: half the pair's ``kappa(h)``, or all of it).
    """
    rows = build_rows(positions, d_min=d_min, obstacles=obstacles, bounds=bounds)
    if variant == "centralised":
        return rows, class_k(rows.h, form=form, gain=alpha)
    rows, scale = split_pairs(rows, share=0.5 if variant == "decentralised" else 1.0)
    return rows, class_k(rows.h, form=form, gain=alpha) * scale


def _solved(rows: BarrierRows, rhs: np.ndarray, u_nom: np.ndarray, *, solver: str,
            max_speed: float | None, prune: bool) -> SafetyFilterResult:
    """Solve the QP with ``solver`` and judge the answer (:func:`_finish`); positions where a
    barrier is already negative are reported as an ``unsafe_state`` event."""
    h_min = float(np.min(rows.h, initial=np.inf))
    events: list[FilterEvent] = []
    if h_min < 0:
        events.append(FilterEvent("unsafe_state",
                                  f"input positions violate a barrier: min h = {h_min:.3e}"))
    if solver == "fast":
        sol = solve_fast(rows, rhs, u_nom, max_speed=max_speed, prune=prune)
    else:
        from apfcheck.cbf.qp import solve_cvxpy  # cvxpy is slow to import; load it on demand

        sol = solve_cvxpy(rows, rhs, u_nom, max_speed=max_speed)
    return _finish(sol, rows, rhs, u_nom, max_speed, h_min, events)


def _finish(sol: QPSolution, rows: BarrierRows, rhs: np.ndarray, u_nom: np.ndarray,
            max_speed: float | None, h_min: float,
            events: list[FilterEvent]) -> SafetyFilterResult:
    u = sol.u
    finite = bool(np.isfinite(u).all())
    violation = constraint_violation(rows, rhs, u, max_speed) if finite else math.inf
    status = sol.status
    duals = sol.duals
    if status == "optimal_inaccurate" and violation <= ACCEPT_TOL:
        events.append(FilterEvent("inaccurate", f"solver status {sol.solver_status}; "
                                                f"max violation {violation:.2e} accepted"))
    elif status != "optimal" or not finite:
        events.append(FilterEvent(
            "fallback", f"solver status {sol.solver_status} (max violation {violation:.2e}): "
                        "every robot stopped, u = 0"))
        u = np.zeros_like(u_nom)
        status = "fallback"
        violation = constraint_violation(rows, rhs, u, max_speed)
        duals = np.zeros(len(rows))
        polished = False
    else:
        polished = sol.polished
    # Every array here is already private to this call, so freezing needs no copy.
    for a in (u, u_nom, rhs, duals):
        a.flags.writeable = False
    return SafetyFilterResult(u, status, sol.solver_status, tuple(events), u_nom, rows, rhs,
                              duals, max_speed, h_min, violation, sol.n_pruned, sol.iterations,
                              polished)
