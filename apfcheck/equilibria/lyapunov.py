"""Lyapunov candidates along the APF closed loop: symbolic dV/dt, certified sign, sublevel sets.

This module owns :func:`check_lyapunov` and its frozen result. For a ``[[lyapunov]]`` table of
the scenario it

* builds dV/dt symbolically from the candidate's own expression and the SymPy potential of
  :class:`~apfcheck.potential.PotentialModel` along the closed loop: the single integrator
  ``q' = -grad U(q)``, or the unicycle driven through its projection point
  ``p = q + l (cos theta, sin theta)`` with ``u = -grad U(p)``, ``v = u . e_theta``,
  ``omega = u . e_theta^perp / l`` (the Robotarium mapping, under which ``p' = u``);
* certifies ``dV/dt < 0`` on the free space of the region, outside a small ball around the
  equilibrium, by interval branch and prune in codac (inside
  :func:`apfcheck.equilibria._codac.interval_rounding`), or finds a state where
  ``dV/dt > 0`` and confirms it in exact rational arithmetic;
* reports the largest level ``c`` such that the component of ``{V < c}`` around the goal stays
  in the certified part of the region: a certified region of attraction of that ball.

Speed saturation ``u -> u min(1, v_max/|u|)`` scales u by a positive factor, so the sign of
dV/dt, and everything certified here, holds for the saturated loop too. It does not plot and it
does not decide claims (see ``proofs/claim_lyapunov.py``).
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import sympy as sp

from apfcheck.equilibria._codac import codac, interval_rounding
from apfcheck.errors import InvalidArgument
from apfcheck.expr import parse_expression
from apfcheck.potential import PotentialModel
from apfcheck.scenario.families import lyapunov_variables

__all__ = ["LyapunovCheck", "LyapunovModel", "LyapunovStatus", "check_lyapunov"]

_NATURAL = codac.EvalMode.NATURAL


class LyapunovStatus(enum.StrEnum):
    """What :func:`check_lyapunov` concluded of a candidate."""

    CERTIFIED = "certified"
    REFUTED = "refuted"
    UNDECIDED = "undecided"


@dataclass(frozen=True)
class LyapunovCheck:
    """Outcome of :func:`check_lyapunov` for one candidate.

    ``status`` is ``CERTIFIED`` (dV/dt < 0 proved on every box of the free region outside
    the ball of radius ``ball`` around the equilibrium), ``REFUTED`` (``witness`` holds an
    exact state with dV/dt > 0) or ``UNDECIDED`` (the budget ran out on ``undecided``
    boxes). ``sublevel`` is the certified level c (None when none could be certified), with
    ``V_goal`` the value at the equilibrium; ``dvdt`` is dV/dt as text.
    """

    id: str
    dynamics: str
    status: LyapunovStatus
    dvdt: str
    goal: tuple[float, float]
    region: tuple[float, float, float, float]
    ball: float
    boxes: int
    certified_boxes: int
    undecided: int
    sublevel: float | None
    V_goal: float | None
    witness: dict[str, Any] | None = None
    notes: tuple[str, ...] = ()
    stats: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class LyapunovModel:
    """A candidate V and its derivative along the closed loop, as SymPy expressions."""

    scenario: Any
    id: str
    expression: str
    dynamics: str
    goal: tuple[float, float]

    @classmethod
    def from_scenario(cls, scenario, index: int) -> LyapunovModel:
        """The ``index``-th ``[[lyapunov]]`` table of ``scenario``."""
        if not 0 <= index < len(scenario.lyapunov):
            raise InvalidArgument(f"no lyapunov[{index}] in scenario {scenario.name!r}")
        table = scenario.lyapunov[index]
        goal = table.goal if table.goal is not None else tuple(scenario.dock.center)
        return cls(scenario, table.id, table.expression, table.dynamics,
                   (float(goal[0]), float(goal[1])))

    @cached_property
    def potential(self) -> PotentialModel:
        """The scenario's static potential (trees, and fires where they repel)."""
        return PotentialModel.from_scenario(self.scenario)

    @cached_property
    def states(self) -> tuple[sp.Symbol, ...]:
        """``(x, y)`` or ``(x, y, theta)``."""
        v = lyapunov_variables(self.dynamics)
        return (v["x"], v["y"], v["theta"]) if self.dynamics == "unicycle" else (v["x"], v["y"])

    @cached_property
    def control_point(self) -> tuple[sp.Expr, sp.Expr]:
        """Where the APF force is evaluated: the centre, or the unicycle's projection point."""
        x, y = self.states[:2]
        if self.dynamics != "unicycle":
            return x, y
        theta = self.states[2]
        ell = sp.Rational(repr(float(self.scenario.robots.projection_distance)))
        return x + ell * sp.cos(theta), y + ell * sp.sin(theta)

    def _at_control_point(self, expr: sp.Expr) -> sp.Expr:
        px, py, gx, gy = self.potential.symbols
        cx, cy = self.control_point
        g0, g1 = (sp.Rational(repr(v)) for v in self.goal)
        return expr.subs({px: cx, py: cy, gx: g0, gy: g1}, simultaneous=True)

    @cached_property
    def V(self) -> sp.Expr:
        """The candidate in the state variables (U is the potential at the control point)."""
        names = lyapunov_variables(self.dynamics)
        parsed = parse_expression(self.expression, key=f"lyapunov {self.id!r}",
                                  variables=names)
        g0, g1 = (sp.Rational(repr(v)) for v in self.goal)
        # min/max/abs stay as they are: their conditions would hold U, and a Piecewise in a
        # condition makes SymPy solve inequalities; dV/dt's Heaviside and sign terms have
        # interval forms (apfcheck.equilibria.intervals.sympy_to_codac).
        return parsed.expr.subs({names["U"]: self._at_control_point(self.potential.expr),
                                 names["gx"]: g0, names["gy"]: g1}, simultaneous=True)

    @cached_property
    def closed_loop(self) -> tuple[sp.Expr, ...]:
        """The state derivative ``(x', y'[, theta'])`` under the APF controller."""
        ux, uy = (-self._at_control_point(g) for g in self.potential.gradient)
        if self.dynamics != "unicycle":
            return ux, uy
        theta = self.states[2]
        c, s = sp.cos(theta), sp.sin(theta)
        ell = sp.Rational(repr(float(self.scenario.robots.projection_distance)))
        v = c * ux + s * uy
        omega = (-s * ux + c * uy) / ell
        return v * c, v * s, omega

    @cached_property
    def dvdt(self) -> sp.Expr:
        """``dV/dt = grad V . f`` along the closed loop."""
        return sp.Add(*(sp.diff(self.V, s) * f
                        for s, f in zip(self.states, self.closed_loop, strict=True)))

    def dvdt_at(self, state) -> sp.Expr:
        """Exact dV/dt at a state given as numbers (rationals of their binary value)."""
        subs = {s: sp.Rational(float(v)) for s, v in zip(self.states, state, strict=True)}
        return self.dvdt.subs(subs)

    @cached_property
    def numpy_dvdt(self):
        from apfcheck.potential.compile import NUMPY_MODULES

        return sp.lambdify(list(self.states), self.dvdt, modules=NUMPY_MODULES, cse=True)


def _codac_function(expr: sp.Expr, states):
    from apfcheck.equilibria.intervals import sympy_to_codac

    X = codac.VectorVar(len(states))
    mapping = {s: X[k] for k, s in enumerate(states)}
    return codac.AnalyticFunction([X], sympy_to_codac(expr, mapping))


def _box_touches_disc(b, center, radius) -> tuple[bool, bool]:
    """(meets the open disc, inside the closed disc) for the (x, y) part of box ``b``."""
    (xlo, xhi), (ylo, yhi) = b[0], b[1]
    cx, cy = center
    near = math.hypot(max(xlo - cx, 0.0, cx - xhi), max(ylo - cy, 0.0, cy - yhi))
    far = math.hypot(max(abs(xlo - cx), abs(xhi - cx)), max(abs(ylo - cy), abs(yhi - cy)))
    return near < radius, far <= radius


def check_lyapunov(scenario, index: int = 0, *, max_boxes: int = 40_000,
                   min_width: float = 1e-4, ball: float | None = None) -> LyapunovCheck:
    """Certify or refute ``dV/dt < 0`` for the scenario's ``index``-th Lyapunov candidate.

    Parameters
    ----------
    scenario
        A validated scenario with at least ``index + 1`` ``[[lyapunov]]`` tables.
    index
        Which candidate.
    max_boxes, min_width
        Branch-and-prune budget (total boxes; the width below which a box is given up).
    ball
        Radius of the excluded ball around the equilibrium (where dV/dt = 0); default 1 % of
        the region's smaller side.

    Returns
    -------
    LyapunovCheck

    Examples
    --------
    >>> from apfcheck.potential._examples import family_scenario
    >>> from dataclasses import replace
    >>> from apfcheck.scenario.model import Lyapunov
    >>> near_dock = Lyapunov("V", "U", region=(0.6, 1.0, -1.0, -0.6))
    >>> s = replace(family_scenario("khatib"), lyapunov=(near_dock,))
    >>> r = check_lyapunov(s, 0, max_boxes=4000)
    >>> r.status is LyapunovStatus.CERTIFIED, round(r.sublevel, 6)
    (True, 0.005)
    """
    if max_boxes < 1 or not min_width > 0:
        raise InvalidArgument(f"max_boxes and min_width must be positive, got "
                              f"max_boxes={max_boxes!r}, min_width={min_width!r}")
    t0 = time.perf_counter()
    lm = LyapunovModel.from_scenario(scenario, index)
    table = scenario.lyapunov[index]
    region = table.region if table.region is not None else tuple(scenario.arena.bounds)
    xmin, xmax, ymin, ymax = region
    eps = ball if ball is not None else 0.01 * min(xmax - xmin, ymax - ymin)
    bodies = [(tuple(t.center), t.radius + scenario.robots.radius) for t in scenario.trees]
    unicycle = lm.dynamics == "unicycle"
    notes: list[str] = list(lm.potential.notes)
    dvdt = lm.dvdt
    with interval_rounding():
        try:
            f_dv = _codac_function(dvdt, lm.states)
            f_v = _codac_function(lm.V, lm.states)
        except InvalidArgument as exc:
            return LyapunovCheck(lm.id, lm.dynamics, LyapunovStatus.UNDECIDED, str(dvdt),
                                 lm.goal, region, eps, 0, 0, 1, None, None,
                                 notes=(*notes, f"no interval form: {exc}"))
        first = [(xmin, xmax), (ymin, ymax)] + ([(-math.pi, math.pi)] if unicycle else [])
        stack = [tuple(first)]
        n_boxes = n_cert = 0
        undecided: list[tuple] = []
        witness = None
        worst = -math.inf  # the largest upper bound of dV/dt over certified boxes
        cp_ell = float(scenario.robots.projection_distance) if unicycle else 0.0
        while stack:
            b = stack.pop()
            n_boxes += 1
            if n_boxes > max_boxes:
                undecided.append(b)
                undecided.extend(stack)
                notes.append(f"box budget max_boxes={max_boxes} exhausted")
                break
            if any(_box_touches_disc(b, c, r)[1] for c, r in bodies):
                continue  # inside a tree body: not free space
            # Around the equilibrium set (control point within eps of the goal) dV/dt = 0.
            if _box_touches_disc(_control_box(b, cp_ell), lm.goal, eps)[1]:
                continue
            enc = f_dv.eval(_NATURAL, codac.IntervalVector([list(iv) for iv in b]))
            if not enc.is_empty() and enc.ub() < 0:
                n_cert += 1
                worst = max(worst, enc.ub())
                continue
            mid = [(lo + hi) / 2 for lo, hi in b]
            with np.errstate(all="ignore"):
                val = float(lm.numpy_dvdt(*mid))
            in_body = any(math.dist(mid[:2], c) <= r for c, r in bodies)
            if (math.isfinite(val) and val > 0 and not in_body
                    and math.dist(_control(mid, cp_ell), lm.goal) > eps):
                exact = lm.dvdt_at(mid)
                if sp.N(exact, 30) > 0:
                    witness = {"state": [float(v) for v in mid],
                               "state_exact": [str(sp.Rational(v)) for v in mid],
                               "dVdt": float(sp.N(exact, 30)), "goal": list(lm.goal)}
                    break
            width = max(hi - lo for lo, hi in b[:2])
            if width < min_width:
                undecided.append(b)
                if len(undecided) > 200:
                    notes.append("more than 200 undecided boxes: stopped")
                    undecided.extend(stack)
                    break
                continue
            k = max(range(len(b)), key=lambda j: (b[j][1] - b[j][0]) * (0.3 if j == 2 else 1))
            m = (b[k][0] + b[k][1]) / 2
            lo_b, hi_b = list(b), list(b)
            lo_b[k], hi_b[k] = (b[k][0], m), (m, b[k][1])
            stack += [tuple(hi_b), tuple(lo_b)]
        sublevel = v_goal = None
        if witness is None:
            sublevel, v_goal = _sublevel(f_v, lm, region, bodies, undecided, eps, unicycle)
    status = (LyapunovStatus.REFUTED if witness else
              LyapunovStatus.CERTIFIED if not undecided else LyapunovStatus.UNDECIDED)
    stats = {"boxes": n_boxes, "certified": n_cert, "undecided": len(undecided),
             "max_boxes": max_boxes, "min_width": min_width,
             "max_certified_dVdt": worst if math.isfinite(worst) else None,
             "seconds": round(time.perf_counter() - t0, 3)}
    return LyapunovCheck(lm.id, lm.dynamics, status, str(dvdt), lm.goal, region, eps, n_boxes,
                         n_cert, len(undecided), sublevel, v_goal, witness, tuple(notes),
                         stats)


def _control_box(b, ell: float):
    """The (x, y) box of the control points of state box ``b``."""
    if len(b) == 2:
        return b
    (xlo, xhi), (ylo, yhi), (tlo, thi) = b
    ts = [tlo, thi] + [k * math.pi / 2 for k in range(-4, 5) if tlo < k * math.pi / 2 < thi]
    cs = [math.cos(t) for t in ts]
    ss = [math.sin(t) for t in ts]
    pad = 1e-12  # float cos/sin at the ends; a sound margin far below any box size used
    return ((xlo + ell * min(cs) - pad, xhi + ell * max(cs) + pad),
            (ylo + ell * min(ss) - pad, yhi + ell * max(ss) + pad))


def _control(state, ell: float) -> tuple[float, float]:
    if len(state) == 3:
        return state[0] + ell * math.cos(state[2]), state[1] + ell * math.sin(state[2])
    return state[0], state[1]


def _sublevel(f_v, lm, region, bodies, undecided, eps, unicycle):
    """The certified level: min of V's lower bound over the region's edges, the tree bodies'
    circles and every undecided box; the component of {V < c} around the goal can reach none
    of them, so it lies in the certified part of the region (plus the eps ball)."""
    xmin, xmax, ymin, ymax = region
    th = [(-math.pi, math.pi)] if unicycle else []
    pieces = []
    n = 64
    for k in range(n):
        a, b = k / n, (k + 1) / n
        xs = (xmin + a * (xmax - xmin), xmin + b * (xmax - xmin))
        ys = (ymin + a * (ymax - ymin), ymin + b * (ymax - ymin))
        pieces += [[xs, (ymin, ymin)], [xs, (ymax, ymax)], [(xmin, xmin), ys], [(xmax, xmax), ys]]
    for (cx, cy), r in bodies:
        for k in range(n):
            a0, a1 = 2 * math.pi * k / n, 2 * math.pi * (k + 1) / n
            px = [cx + r * math.cos(a) for a in (a0, a1)]
            py = [cy + r * math.sin(a) for a in (a0, a1)]
            # The chord's box, widened by the sagitta so it covers the arc.
            sag = r * (1 - math.cos((a1 - a0) / 2)) + 1e-12
            pieces.append([(min(px) - sag, max(px) + sag), (min(py) - sag, max(py) + sag)])
    pieces = [p + th for p in pieces] + [list(b) for b in undecided]
    c = math.inf
    for p in pieces:
        enc = f_v.eval(_NATURAL, codac.IntervalVector([list(iv) for iv in p]))
        c = min(c, -math.inf if enc.is_empty() else enc.lb())
    # An equilibrium state: the control point at the goal (heading 0 for the unicycle).
    ell = float(lm.scenario.robots.projection_distance) if unicycle else 0.0
    gx = lm.goal[0] - ell
    point = [[gx, gx], [lm.goal[1], lm.goal[1]]] + ([[0.0, 0.0]] if unicycle else [])
    enc_goal = f_v.eval(_NATURAL, codac.IntervalVector(point))
    v_goal = enc_goal.ub()
    if not math.isfinite(c) or not v_goal < c:
        return None, (v_goal if math.isfinite(v_goal) else None)
    return c, v_goal
