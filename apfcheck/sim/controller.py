"""The controller's pieces outside the compiled step: the APF force API and the safety filter.

The force is :func:`apf_force`, the negative gradient printed from the SymPy potential
(:mod:`apfcheck.sim.codegen`); the kernels use the same generated functions.  The safety-filter
hook hands the nominal velocities to :func:`apfcheck.cbf.safety_filter` (imported lazily, it is
another subsystem) and never runs unfiltered when a filter was asked for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from apfcheck.errors import InvalidArgument, SolverFailure
from apfcheck.potential import static_repellers
from apfcheck.scenario import Scenario
from apfcheck.sim.state import ROBOTARIUM_GAMMA, ROBOTARIUM_SAFETY_RADIUS

__all__ = ["CBF_ALPHA", "FilterOutcome", "apf_force", "apply_filter"]

#: Class-K gain of the linear CBF (``filter="cbf"``), per unit time.  The paper's §2.6 gives no
#: value; 1.0 lets h decay at most like e^{-t}.
CBF_ALPHA = 1.0


def apf_force(scenario: Scenario, points, goals) -> np.ndarray:
    """APF force ``-grad U`` on robots at ``points`` (N, 2) pursuing ``goals`` (N, 2).

    Static repellers of the scenario plus, when ``potential.robots_repel``, every other robot
    of ``points``.  Evaluated with the generated code the kernels use (no saturation).

    A robot exactly at a pole of the potential (rho = 0: on a body's surface with
    ``distance = "surface"``, on a repeller's centre with ``"center"``) gets ``nan`` in both
    components: the force is undefined there, and the simulator holds such a robot still.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> apf_force(load_scenario("paper"), [[0.5, 0.5]], [[0.0, 0.0]]).tolist()
    [[-0.5, -0.5]]
    >>> apf_force(load_scenario("paper"), [[0.100368, -0.185595]], [[0.0, 0.0]]).tolist()
    [[nan, nan]]
    """
    pts = np.asarray(points, dtype=float)
    gl = np.broadcast_to(np.asarray(goals, dtype=float), pts.shape)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise InvalidArgument(f"points must have shape (N, 2), got points.shape={pts.shape}")
    from apfcheck.sim.codegen import force_module

    gen = force_module(scenario)
    pot = scenario.potential
    reps = [(r.center[0], r.center[1], r.offset, r.rho0) for r in static_repellers(scenario)]
    pair_off = 2 * scenario.robots.radius if pot.distance == "surface" else 0.0
    out = np.zeros_like(pts)
    for i, (x, y) in enumerate(pts):
        gx, gy = gen.grad_att(x, y, gl[i, 0], gl[i, 1], pot.k_att)
        others = [(p[0], p[1], pair_off, pot.rho0) for j, p in enumerate(pts)
                  if j != i] if pot.robots_repel else []
        for cx, cy, off, rho0 in reps + others:
            rho = gen.rep_rho(x, y, cx, cy, off)
            if rho == 0.0 or rho == -off:
                # A pole (as in the kernels): no direction, and 1/rho would divide by zero.
                gx = gy = math.nan
                break
            if rho <= rho0 or not gen.FINITE_REACH:
                hx, hy = gen.grad_rep_inside(x, y, cx, cy, off, pot.k_rep, rho0, gl[i, 0],
                                             gl[i, 1])
                gx, gy = gx + hx, gy + hy
        out[i] = (-gx, -gy)
    return out


@dataclass(frozen=True)
class FilterOutcome:
    """What the safety filter returned for one step: velocities (N, 2) and solver status."""

    u: np.ndarray
    status: str


def apply_filter(kind: str, points: np.ndarray, u_nominal: np.ndarray, scenario: Scenario
                 ) -> FilterOutcome:
    """Pass nominal velocities through the safety filter ``kind`` (``robotarium`` or ``cbf``).

    ``robotarium`` is the published script's certificate (gamma h^3, gamma = 100, safety radius
    0.17 between control points); ``cbf`` is the paper's §2.6 linear form with
    ``d_min = cbf.d_min`` (default two robot radii), the QP posed as ``cbf.variant`` says,
    ``alpha = cbf.alpha`` (default
    ``CBF_ALPHA``), the speed bound and the trees.

    Raises
    ------
    SolverFailure
        If :mod:`apfcheck.cbf` is not installed: a run never silently goes unfiltered.
    """
    try:
        from apfcheck.cbf import safety_filter
    except ImportError:
        raise SolverFailure("cbf", "apfcheck.cbf not available") from None
    if kind == "robotarium":
        res = safety_filter(points, u_nominal, d_min=ROBOTARIUM_SAFETY_RADIUS,
                            alpha=ROBOTARIUM_GAMMA, form="robotarium")
    elif kind == "cbf":
        obstacles = np.array([(t.center[0], t.center[1], t.radius + scenario.robots.radius)
                              for t in scenario.trees], dtype=float).reshape(-1, 3)
        res = safety_filter(points, u_nominal, d_min=scenario.cbf_d_min,
                            alpha=scenario.cbf.alpha, max_speed=scenario.robots.max_speed,
                            obstacles=obstacles, form="linear", variant=scenario.cbf.variant)
    else:
        raise InvalidArgument(f"filter must be 'robotarium' or 'cbf', got filter={kind!r}")
    u = np.asarray(res.u, dtype=float)
    status = str(res.status)
    if u.shape != u_nominal.shape or not np.all(np.isfinite(u)):
        # A failed solve gives no usable velocity; holding still is the conservative fallback,
        # and the status is logged as an event by the caller.
        return FilterOutcome(np.zeros_like(u_nominal), status)
    return FilterOutcome(u, status)
