"""Certified enumeration of one robot's critical points: Krawczyk, branch and prune, rings.

This module owns :func:`find_critical_points` and its frozen results. It proves three things
for a goal, with codac interval enclosures (:mod:`apfcheck.equilibria.intervals`):

* each reported point is the only zero of grad U in its enclosure (Krawczyk test), and its type
  follows from the interval Hessian (the hull of both branches on a switching circle);
* every other box of the domain (the arena, joined with a square around a ring of critical
  points that crosses its edge or comes within a margin of it) holds no zero: 0 is not in
  the gradient enclosure, or not in ``d . grad U`` for one direction ``d``, or the radial
  bound near a pole is negative;
* around a pole that is also the goal, U is radial up to the next repeller's reach, so its
  critical set there is a union of circles, found by a 1-D interval Newton on U'(r).

Boxes none of these settles are returned as ``undecided`` and make ``complete`` false. The
numbers in the report are checked again in mpmath (:mod:`apfcheck.equilibria.revalidate`).
It does not plot, and it does not decide claims.
"""

from __future__ import annotations

import enum
import itertools
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
import sympy as sp

from apfcheck.analysis.radial import radial_profile
from apfcheck.equilibria._codac import codac, with_interval_rounding
from apfcheck.equilibria.candidates import newton_candidates, newton_refine, start_points
from apfcheck.equilibria.index import domain_cells, domain_winding, hole_winding, outer_winding
from apfcheck.equilibria.intervals import IntervalModel, sympy_to_codac
from apfcheck.equilibria.scale_free import critical_point_model_for
from apfcheck.errors import InvalidArgument
from apfcheck.potential import exact
from apfcheck.scenario.tracing import reads_cache, traced_cache
from apfcheck.settings import Settings, get_profile

__all__ = ["TYPES", "CriticalPoint", "EquilibriumReport", "Krawczyk", "Ring", "check_goal",
           "classify_zero", "find_critical_points", "interval_model", "krawczyk", "prove_hole",
           "radial_functions", "ring_roots"]

TYPES = ("minimum", "saddle", "maximum", "degenerate", "undecided")
_NATURAL = codac.EvalMode.NATURAL
Box = tuple[tuple[float, float], tuple[float, float]]
#: How the notes of a budget that stopped the branch and prune begin.
_BUDGET_NOTES = ("box budget ", "undecided-box budget ")


@dataclass(frozen=True)
class Ring:
    """A circle of critical points ``|q - center| = radius`` (radial potential around a pole)."""

    center: tuple[float, float]
    radius: float
    radius_enclosure: tuple[float, float]
    radial_type: str


@dataclass(frozen=True)
class CriticalPoint:
    """One critical point (or ring) of U for one goal.

    ``certified`` means the enclosure is proved to hold exactly one zero (for a ring: the
    radius enclosure holds exactly one root of U'(r)) and ``type`` is proved by the interval
    Hessian. ``index`` is the Poincare-Hopf index (+1, -1; 0 for a ring; None if unknown).
    ``revalidated`` is set by the mpmath re-check (None when it was not run).
    """

    point: tuple[float, float]
    type: str
    U: float
    hessian_eigenvalues: tuple[float, float]
    certified: bool
    enclosure: Box
    index: int | None = None
    on_switching_circle: bool = False
    ring: Ring | None = None
    revalidated: bool | None = None
    revalidation: str = ""

    def to_json_dict(self) -> dict[str, Any]:
        """The equilibria JSON entry (docs/json.md), with ``index``, ``on_switching_circle``,
        ``ring``, ``revalidated`` and ``revalidation``."""
        out: dict[str, Any] = {
            "point": [float(self.point[0]), float(self.point[1])],
            "type": self.type,
            "U": _json_float(self.U),
            "hessian_eigenvalues": [_json_float(v) for v in self.hessian_eigenvalues],
            "certified": bool(self.certified),
            "enclosure": [[float(a), float(b)] for a, b in self.enclosure],
            "index": self.index,
            "on_switching_circle": bool(self.on_switching_circle),
            "revalidated": self.revalidated,
            "revalidation": self.revalidation,
        }
        if self.ring is not None:
            out["ring"] = {"center": list(self.ring.center), "radius": self.ring.radius,
                           "radius_enclosure": list(self.ring.radius_enclosure),
                           "radial_type": self.ring.radial_type}
        return out


def _json_float(v: float) -> float | str:
    v = float(v)
    if math.isfinite(v):
        return v
    return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")


@dataclass(frozen=True)
class EquilibriumReport:
    """Every critical point of one robot's U for one goal, with the completeness evidence.

    ``complete`` is true only when no box stayed undecided, every point is certified with a
    known index, and ``index_sum == boundary_winding``. ``boundary_winding`` is the winding of
    grad U along the domain's boundary minus one per proved hole (None when it could not be
    certified). ``domain`` lists the rectangles ``(xmin, xmax, ymin, ymax)`` whose union is
    the domain certified: the arena, then the square around each ring of critical points that
    crosses the arena's edge or comes within a margin of it (see ``notes``). ``stats`` records
    the budget and box counts.
    """

    scenario: str
    goal: tuple[float, float]
    critical_points: tuple[CriticalPoint, ...]
    index_sum: int | None
    boundary_winding: int | None
    complete: bool
    undecided: tuple[Box, ...] = ()
    outer_winding: int | None = None
    holes: tuple[tuple[tuple[float, float], float], ...] = ()
    notes: tuple[str, ...] = ()
    stats: Mapping[str, Any] = field(default_factory=dict)
    domain: tuple[tuple[float, float, float, float], ...] = ()

    def at_goal(self, *, tol: float = 1e-6) -> CriticalPoint | None:
        """The critical point at the goal itself, if there is one."""
        for cp in self.critical_points:
            if cp.ring is None and math.dist(cp.point, self.goal) <= tol:
                return cp
        return None

    def others(self, *, tol: float = 1e-6) -> tuple[CriticalPoint, ...]:
        """Critical points (and rings) other than the goal."""
        g = self.at_goal(tol=tol)
        return tuple(cp for cp in self.critical_points if cp is not g)

    @property
    def exhausted_budgets(self) -> tuple[str, ...]:
        """The notes saying which work budget (a :class:`~apfcheck.settings.Settings` field,
        with its value) stopped the branch and prune, e.g. ``box budget max_boxes=10
        exhausted``; empty when the paving ran to its end."""
        return tuple(n for n in self.notes if n.startswith(_BUDGET_NOTES))

    def to_json_dict(self) -> dict[str, Any]:
        """The equilibria JSON (docs/json.md), with ``undecided``, ``outer_winding``, ``holes``,
        ``notes`` and ``stats``.

        Examples
        --------
        >>> from apfcheck.scenario import load_scenario
        >>> rep = find_critical_points(load_scenario("paper"), (0.9, -0.9), revalidate=False)
        >>> d = rep.to_json_dict()
        >>> d["complete"], d["index_sum"] == d["boundary_winding"]
        (True, True)
        """
        return {
            "scenario": self.scenario,
            "goal": [float(self.goal[0]), float(self.goal[1])],
            "critical_points": [cp.to_json_dict() for cp in self.critical_points],
            "index_sum": self.index_sum,
            "boundary_winding": self.boundary_winding,
            "complete": bool(self.complete),
            "undecided": [[list(b[0]), list(b[1])] for b in self.undecided],
            "outer_winding": self.outer_winding,
            "holes": [{"center": list(c), "radius": r} for c, r in self.holes],
            "notes": list(self.notes),
            "stats": dict(self.stats),
            "domain": [list(rect) for rect in self.domain],
        }


@traced_cache(maxsize=16)  # lru_cache that keeps the scenario keys read (sensitivity pass)
def _interval_model_cached(scenario, parked: tuple) -> IntervalModel:
    return critical_point_model_for(scenario, parked=parked)


@with_interval_rounding
def interval_model(scenario, *, parked: Sequence[Sequence[float]] = ()) -> IntervalModel:
    """The (cached) :class:`IntervalModel` the enumeration certifies on, for ``scenario``
    with ``parked`` robots: grad U, or for the navigation function its scale-free map
    (:mod:`apfcheck.equilibria.scale_free`)."""
    key = tuple((float(p[0]), float(p[1])) for p in parked)
    return _interval_model_cached(scenario, key)


# --- Krawczyk -------------------------------------------------------------------------------

def _I(v: float) -> codac.Interval:
    return codac.Interval(float(v))


class Krawczyk(enum.StrEnum):
    """What the Krawczyk test says of a box: exactly one zero, none, or it cannot tell."""

    UNIQUE = "unique"
    NONE = "none"
    UNKNOWN = "unknown"


@with_interval_rounding
def krawczyk(im: IntervalModel, bounds: Box, goal) -> tuple[Krawczyk, Box | None]:
    """Krawczyk test for grad U = 0 on ``bounds``.

    Returns ``(Krawczyk.UNIQUE, K)`` when the Krawczyk image K lies in the interior of the box
    (the box then holds exactly one zero, which also lies in K), ``(Krawczyk.NONE, None)`` when
    K misses the box (no zero), and ``(Krawczyk.UNKNOWN, None)`` otherwise. The Jacobian
    enclosure is the interval Hessian, which on a switching circle is the hull of both
    branches; the mean-value inclusion still holds there because grad U is continuous and
    piecewise C^1.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> im = interval_model(load_scenario("paper"))
    >>> krawczyk(im, ((0.85, 0.95), (-0.95, -0.85)), (0.9, -0.9))[0]
    <Krawczyk.UNIQUE: 'unique'>
    """
    (xlo, xhi), (ylo, yhi) = bounds
    m = ((xlo + xhi) / 2, (ylo + yhi) / 2)
    fm = im.gradient(((m[0], m[0]), (m[1], m[1])), goal)
    J = im.hessian(bounds, goal)
    if any(J[i][j].is_unbounded() or J[i][j].is_empty() for i in range(2) for j in range(2)):
        return Krawczyk.UNKNOWN, None
    if fm.is_unbounded() or fm.is_empty():
        return Krawczyk.UNKNOWN, None
    mid = np.array([[J[i][j].mid() for j in range(2)] for i in range(2)])
    try:
        Y = np.linalg.inv(mid)
    except np.linalg.LinAlgError:
        return Krawczyk.UNKNOWN, None
    if not np.all(np.isfinite(Y)):
        return Krawczyk.UNKNOWN, None
    X = (codac.Interval(xlo, xhi), codac.Interval(ylo, yhi))
    dx = (X[0] - _I(m[0]), X[1] - _I(m[1]))
    K = []
    for i in range(2):
        k = _I(m[i]) - (_I(Y[i][0]) * fm[0] + _I(Y[i][1]) * fm[1])
        for j in range(2):
            c = _I(1.0 if i == j else 0.0) - (_I(Y[i][0]) * J[0][j] + _I(Y[i][1]) * J[1][j])
            k = k + c * dx[j]
        K.append(k)
    if any(K[i].is_empty() or K[i].is_disjoint(X[i]) for i in range(2)):
        return Krawczyk.NONE, None
    if all(X[i].lb() < K[i].lb() and K[i].ub() < X[i].ub() for i in range(2)):
        return Krawczyk.UNIQUE, ((K[0].lb(), K[0].ub()), (K[1].lb(), K[1].ub()))
    return Krawczyk.UNKNOWN, None


def classify_zero(im: IntervalModel, bounds: Box, goal) -> tuple[str, int | None]:
    """Type and index from the interval Hessian over a box holding one zero."""
    H = im.hessian(bounds, goal)
    a, c = H[0][0], H[1][1]
    b = H[0][1] | H[1][0]
    det = a * c - codac.sqr(b)
    if det.lb() > 0:
        if a.lb() > 0:
            return "minimum", 1
        if a.ub() < 0:
            return "maximum", 1
        return "undecided", 1
    if det.ub() < 0:
        return "saddle", -1
    return "degenerate", None


def _on_circle(im: IntervalModel, bounds: Box) -> bool:
    for g in im.groups:
        rho = im.rho_range(g, bounds)
        if any(rho.lb() <= r0 <= rho.ub() for r0 in g.rho0):
            return True
    return False


def _regular(im: IntervalModel, bounds: Box, goal) -> bool:
    """Whether every matrix in the interval Hessian over the box is nonsingular."""
    H = im.polar_hessian(bounds, goal)
    det = H[0][0] * H[1][1] - H[0][1] * H[1][0]
    return not det.is_unbounded() and not det.contains(0.0)


def _certify_point(im: IntervalModel, p: np.ndarray, goal, *, r_max: float
                   ) -> tuple[Box, Box] | None:
    """(small box, large box) around a Newton point, both proved to hold exactly one zero.

    The small box comes from the Krawczyk test. The large one only needs a regular interval
    Jacobian: on a convex box where every matrix of the hull is nonsingular, grad U(x) -
    grad U(y) = M (x - y) with M in the hull (grad U is continuous and piecewise C^1), so
    grad U is injective there and the zero in the small box is the only one.
    """
    r = max(1e-9, 1e-9 * float(np.max(np.abs(p))))
    small = None
    while r <= r_max:
        box = ((p[0] - r, p[0] + r), (p[1] - r, p[1] + r))
        if krawczyk(im, box, goal)[0] is Krawczyk.UNIQUE:
            small = box
            break
        r *= 10.0
        if r > 1e-5:
            return None
    if small is None:
        return None
    big = small
    while r * 2 <= r_max:
        box = ((p[0] - 2 * r, p[0] + 2 * r), (p[1] - 2 * r, p[1] + 2 * r))
        if not _regular(im, box, goal):
            break
        big, r = box, 2 * r
    return small, big


# --- holes and rings ------------------------------------------------------------------------

def _disc_box(center, radius) -> Box:
    return ((center[0] - radius, center[0] + radius), (center[1] - radius, center[1] + radius))


def prove_hole(im: IntervalModel, k: int, goal) -> float | None:
    """Largest tried radius (centre distance) of a disc around group k's pole on which
    e_r . grad U < 0 is proved, or None."""
    g = im.groups[k]
    r = 0.5 * min(g.rho0)
    for _ in range(30):
        radius = g.offset + r
        if im.radial_bound(k, _disc_box(g.center, radius), goal) < 0:
            return radius
        r /= 2
    return None


@dataclass(frozen=True)
class _RingRegion:
    center: tuple[float, float]
    r_in: float
    r_out: float


@dataclass(frozen=True, eq=False)
class _Arc:
    """Arcs of zeros of grad U around the pole at the goal.

    Outside the pole's proved hole and out of every other repeller's reach, U depends on the
    distance r to the goal only, so grad U vanishes exactly where U'(r) does. A circle
    U'(r) = 0 that is partly free of the other repellers (a whole free circle is a ring,
    settled before the branch and prune) carries an arc of zeros, a continuum: the enumeration
    is incomplete whatever else happens, and no box holding a point of the arc can be settled.
    ``free`` samples the arcs (points on the circles, outside every other reach).
    """

    center: tuple[float, float]
    r_in: float
    f1: Any
    free: np.ndarray
    #: Samples of whole rings that come within ``Settings.arc_width`` of the edge of their
    #: radial region (another repeller's reach), and their spacing.
    edge: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    edge_spacing: float = 0.0

    @staticmethod
    def _near(pts: np.ndarray, b: Box, m: float) -> bool:
        px, py = pts[:, 0], pts[:, 1]
        return bool(np.any((px >= b[0][0] - m) & (px <= b[0][1] + m)
                           & (py >= b[1][0] - m) & (py <= b[1][1] + m)))

    def holds_zeros(self, b: Box) -> tuple[float, float] | None:
        """The box's distance range to the pole if it holds, or is near, a sampled point of an
        arc or of a ring at the edge of its region, and U'(r) may vanish on it, else None.

        The margin for arcs is the box's own width: it takes in the arc's ends, where it runs
        into another repeller's reach; the repulsion there starts from zero with zero slope,
        so grad U stays nearly zero and the boxes are as hopeless as the arc's own, only
        slower to fail. A whole ring just inside another repeller's reach has the same
        trouble where it touches that reach; there the margin is the sampling step only."""
        m = max(b[0][1] - b[0][0], b[1][1] - b[1][0])
        if not (self._near(self.free, b, m) or self._near(self.edge, b, self.edge_spacing)):
            return None
        lo, hi = _box_dist_range(b, self.center)
        if lo <= self.r_in:
            return None
        if not self.f1.eval(_NATURAL, codac.IntervalVector([[lo, hi]])).contains(0.0):
            return None
        return lo, hi


#: Angles at which arcs and edge rings are sampled (see ``_Arc``).
_ARC_SAMPLES = 3600


def _circle(center, r: float, samples: int = _ARC_SAMPLES) -> np.ndarray:
    """``samples`` points of the circle of radius ``r`` around ``center``, shape (samples, 2)."""
    t = np.linspace(0.0, 2 * np.pi, samples, endpoint=False)
    return np.stack([center[0] + r * np.cos(t), center[1] + r * np.sin(t)], axis=1)


def _free_arc_points(center, others, radii, *, samples: int = _ARC_SAMPLES
                     ) -> np.ndarray | None:
    """Points of the circles of radius in ``radii`` around ``center`` that lie outside every
    disc of ``others`` ((centre, radius) pairs), sampled at ``samples`` angles; None unless
    some circle is partly (not wholly) covered.

    Examples
    --------
    >>> pts = _free_arc_points((0.0, 0.0), [((1.0, 0.0), 1.0)], [1.0], samples=8)
    >>> (pts.round(3) + 0.0).tolist()  # the unit circle outside the disc: |angle| > 60 degrees
    [[0.0, 1.0], [-0.707, 0.707], [-1.0, 0.0], [-0.707, -0.707], [0.0, -1.0]]
    """
    out = []
    partial = False
    for r in radii:
        pts = _circle(center, r, samples)
        covered = np.zeros(len(pts), bool)
        for c, reach in others:
            covered |= np.hypot(pts[:, 0] - c[0], pts[:, 1] - c[1]) <= reach
        if covered.any() and not covered.all():
            partial = True
            out.append(pts[~covered])
    return np.concatenate(out) if partial else None


@lru_cache(maxsize=64)
def radial_functions(im: IntervalModel, k: int):
    """U'(r) and U''(r) around group ``k``'s centre with the goal there, as codac functions.

    Only valid where no other repeller reaches (the caller keeps r below that): there
    ``U = k_att r^2 / 2 + sum phi_i(r)`` over the group's members, with phi the SymPy radial
    profile of eq. (2), each member switched off past its own rho0.
    """
    p = radial_profile()
    r = sp.Symbol("r", positive=True)
    d1 = im.model.k_att * r
    d2 = im.model.k_att
    for i in im.groups[k].members:
        rho0 = exact(im.model.repellers[i].rho0)
        subs = {p.k_rep: im.model.k_rep, p.rho0: rho0, p.rho: r}
        d1 += sp.Piecewise((p.dphi.subs(subs), r <= rho0), (0, True))
        d2 += sp.Piecewise((p.d2phi.subs(subs), r <= rho0), (0, True))
    R = codac.VectorVar(1)
    return (codac.AnalyticFunction([R], sympy_to_codac(d1, {r: R[0]})),
            codac.AnalyticFunction([R], sympy_to_codac(d2, {r: R[0]})))


def ring_roots(f1, f2, lo: float, hi: float, *, tol: float = 1e-12, budget: int = 4000):
    """Roots of U'(r) on [lo, hi] by 1-D branch and prune with a Krawczyk test.

    Returns (roots as (lo, hi, type), undecided intervals)."""
    roots, undecided = [], []
    stack = [(lo, hi)]
    steps = 0
    while stack:
        a, b = stack.pop()
        steps += 1
        box = codac.IntervalVector([[a, b]])
        v = f1.eval(_NATURAL, box)
        if not v.contains(0.0):
            continue
        d = f2.eval(_NATURAL, box)
        if not d.is_unbounded() and not d.contains(0.0):
            m = (a + b) / 2
            fm = f1.eval(_NATURAL, codac.IntervalVector([[m, m]]))
            y = 1.0 / d.mid()
            K = _I(m) - _I(y) * fm + (_I(1.0) - _I(y) * d) * (codac.Interval(a, b) - _I(m))
            if K.is_disjoint(codac.Interval(a, b)):
                continue
            if a < K.lb() and K.ub() < b:
                lo_k, hi_k = K.lb(), K.ub()
                for _ in range(30):  # contract: Krawczyk images of K stay inside K
                    I2 = codac.Interval(lo_k, hi_k)
                    m2 = (lo_k + hi_k) / 2
                    d2 = f2.eval(_NATURAL, codac.IntervalVector([[lo_k, hi_k]]))
                    f2m = f1.eval(_NATURAL, codac.IntervalVector([[m2, m2]]))
                    K2 = (_I(m2) - _I(1.0 / d2.mid()) * f2m
                          + (_I(1.0) - _I(1.0 / d2.mid()) * d2) * (I2 - _I(m2))) & I2
                    if K2.is_empty() or K2.diam() >= 0.9 * (hi_k - lo_k):
                        break
                    lo_k, hi_k = K2.lb(), K2.ub()
                roots.append((lo_k, hi_k, "minimum" if d.lb() > 0 else "maximum"))
                continue
        if b - a < tol or steps > budget:
            undecided.append((a, b))
            continue
        m = (a + b) / 2
        stack += [(m, b), (a, m)]
    return roots, undecided


# --- branch and prune -----------------------------------------------------------------------

def _inside_box(inner: Box, outer: Box) -> bool:
    return (outer[0][0] <= inner[0][0] and inner[0][1] <= outer[0][1]
            and outer[1][0] <= inner[1][0] and inner[1][1] <= outer[1][1])


def _overlaps(a: Box, b: Box) -> bool:
    return (a[0][0] <= b[0][1] and b[0][0] <= a[0][1] and a[1][0] <= b[1][1]
            and b[1][0] <= a[1][1])


def _box_dist_range(bounds: Box, center) -> tuple[float, float]:
    (xlo, xhi), (ylo, yhi) = bounds
    cx, cy = center
    dx = max(xlo - cx, 0.0, cx - xhi)
    dy = max(ylo - cy, 0.0, cy - yhi)
    far_x = max(abs(xlo - cx), abs(xhi - cx))
    far_y = max(abs(ylo - cy), abs(yhi - cy))
    return math.hypot(dx, dy), math.hypot(far_x, far_y)


def _inside_disc(bounds: Box, center, radius: float) -> bool:
    """``_box_dist_range(bounds, center)[1] < radius``, with an early exit per axis (the far
    distance is at least its x and its y part)."""
    (xlo, xhi), (ylo, yhi) = bounds
    far_x = max(abs(xlo - center[0]), abs(xhi - center[0]))
    if far_x >= radius:
        return False
    far_y = max(abs(ylo - center[1]), abs(yhi - center[1]))
    return far_y < radius and math.hypot(far_x, far_y) < radius


def _excluded(im: IntervalModel, bounds: Box, goal) -> bool:
    """Whether the box provably holds no zero of grad U (in the domain).

    Cheapest and tightest first: the polar enclosure (exact phi' ranges), then ``d . grad U``
    for the gradient direction at the centre and the tangential directions of nearby
    repellers, then the radial pole bound. codac's Cartesian enclosure is kept for the last
    resort (:func:`_excluded_cartesian`).
    """
    terms = im.polar_terms(bounds, goal)
    px, py = im.polar_gradient(bounds, goal, terms=terms)
    if not px.contains(0.0) or not py.contains(0.0):
        return True
    (xlo, xhi), (ylo, yhi) = bounds
    mx, my = (xlo + xhi) / 2, (ylo + yhi) / 2
    near = []
    for k, g in enumerate(im.groups):
        cx, cy = g.center
        lo = math.hypot(max(xlo - cx, 0.0, cx - xhi), max(ylo - cy, 0.0, cy - yhi))
        if lo - g.offset > max(g.rho0):
            continue
        hi = math.hypot(max(abs(xlo - cx), abs(xhi - cx)), max(abs(ylo - cy), abs(yhi - cy)))
        if hi - g.offset >= 0.0:
            near.append((k, g, lo - g.offset, hi - g.offset))
    bounded = not (px.is_unbounded() or py.is_unbounded())
    if bounded:
        v = np.array(im.direction_hint((mx, my), goal))
        norm = float(np.hypot(*v))
        directions = [v / norm] if math.isfinite(norm) and norm > 0 else []
        # Across a switching circle grad U changes fast only along e_r, so the tangential
        # component often excludes a box the full gradient cannot.
        for _, g, _, _ in near:
            e = np.array([mx - g.center[0], my - g.center[1]])
            n = float(np.hypot(*e))
            if n > 0:
                directions.append(np.array([-e[1], e[0]]) / n)
        for d in directions:
            val = im.polar_directional(bounds, goal, d, terms=terms)
            if val.lb() > 0 or val.ub() < 0:
                return True
    for k, g, rho_lo, _ in near:
        if rho_lo < 0.5 * min(g.rho0) and im.radial_bound(k, bounds, goal) < 0:
            return True
    return False


def _excluded_cartesian(im: IntervalModel, bounds: Box, goal) -> bool:
    """Whether codac's Cartesian enclosure of grad U over the box misses 0.

    Sound but almost never sharper than the polar enclosure of :func:`_excluded` (it settled
    no box of the presets), so it is only tried before a box is given up as undecided.
    """
    px, py = im.polar_gradient(bounds, goal)
    if px.is_unbounded() or py.is_unbounded():
        return False  # the box reaches a pole, where the Cartesian formula is not used
    gx, gy = im.near_gradient(bounds, goal)
    return not gx.contains(0.0) or not gy.contains(0.0)


def _excluded_near_zero(im: IntervalModel, bounds: Box, goal, small: Box, Y: np.ndarray
                        ) -> bool:
    """Preconditioned mean-value exclusion next to a certified zero z in ``small``.

    For q in the box, grad U(q) = M (q - z) with M in the Hessian hull over the box spanning
    both, so ``Y grad U(q)`` lies in ``(Y J)(B - small)``; with ``Y`` the inverse Hessian at
    the zero, ``Y J`` is close to the identity and the test stays sharp even at saddles whose
    Hessian is ill-conditioned. The box must not meet ``small``.
    """
    if _overlaps(bounds, small):
        return False
    # Budget, not soundness: the test is sharp only for boxes about one width from the zero
    # (farther out the ordinary tests of _excluded are the ones that work, and the hull
    # Jacobian only widens); in the presets it settled nothing beyond 1.5 widths.
    w = max(bounds[0][1] - bounds[0][0], bounds[1][1] - bounds[1][0])
    gap = max(bounds[0][0] - small[0][1], small[0][0] - bounds[0][1],
              bounds[1][0] - small[1][1], small[1][0] - bounds[1][1])
    if gap > 1.5 * w:
        return False
    hull = ((min(bounds[0][0], small[0][0]), max(bounds[0][1], small[0][1])),
            (min(bounds[1][0], small[1][0]), max(bounds[1][1], small[1][1])))
    J = im.polar_hessian(hull, goal)
    if any(J[i][j].is_unbounded() for i in range(2) for j in range(2)):
        return False
    D = (codac.Interval(bounds[0][0] - small[0][1], bounds[0][1] - small[0][0]),
         codac.Interval(bounds[1][0] - small[1][1], bounds[1][1] - small[1][0]))
    for i in range(2):
        v = codac.Interval(0.0)
        for j in range(2):
            t = _I(Y[i][0]) * J[0][j] + _I(Y[i][1]) * J[1][j]
            v = v + t * D[j]
        if not v.contains(0.0):
            return True
    return False


def _body_windings(im, goal, bodies, points, bounds, outer: int, notes: list[str]
                   ) -> int | None:
    """``outer`` minus the winding of grad U around each body (a disc outside the domain).

    The winding along the body's own circle is that along a square hugging it minus the
    indices of the critical points between the two (all found by the paving, which covers the
    square minus the disc). Returns None, with a note, when a square cannot be certified.
    """
    xmin, xmax, ymin, ymax = bounds
    total = outer
    for c, r in bodies:
        gaps = [math.dist(c, o) - r - ro for o, ro in bodies if o != c]
        room = min([*gaps, c[0] - r - xmin, xmax - c[0] - r, c[1] - r - ymin,
                    ymax - c[1] - r])
        w = None
        for frac in (0.25, 0.1, 0.5):
            h = r + frac * min(r, max(room, 0.0))
            if h <= r or h - r >= room:
                continue
            w = outer_winding(im, goal, (c[0] - h, c[0] + h, c[1] - h, c[1] + h))
            if w is not None:
                break
        if w is None:
            notes.append(f"the winding of grad U around the body at {list(c)} could not be "
                         "certified: the index check is off")
            return None
        inside = [cp.index for cp in points if cp.ring is None
                  and max(abs(cp.point[0] - c[0]), abs(cp.point[1] - c[1])) < h]
        if any(i is None for i in inside):
            return None
        total -= w - sum(inside)
    return total


def _disc_in_rect(center, radius: float, rect) -> bool:
    xmin, xmax, ymin, ymax = rect
    return (xmin < center[0] - radius and center[0] + radius < xmax
            and ymin < center[1] - radius and center[1] + radius < ymax)


def _ring_square(center, r_ring: float, r_out: float) -> tuple[float, float, float, float]:
    """The square around ``center`` circumscribing the disc of radius ``R``, where ``R`` lies
    past the outermost ring ``r_ring`` by half the room to ``r_out`` (the radial region's
    edge), and by at most half the ring's radius.

    Its sides stay at distance at least ``R - r_ring`` from every ring, where U'(r) has no
    zero, so grad U is nonzero (and its winding certifiable) where they run near the ring.

    Examples
    --------
    >>> _ring_square((0.0, 0.0), 0.2, 0.3)
    (-0.25, 0.25, -0.25, 0.25)
    """
    radius = r_ring + 0.5 * min(r_out - r_ring, r_ring)
    return (center[0] - radius, center[0] + radius, center[1] - radius, center[1] + radius)


def _domain(bounds, squares, notes: list[str]) -> tuple[tuple[float, float, float, float], ...]:
    """The rectangles whose union is certified: the arena, then each ring's square that does
    not lie inside the arena, with a note saying so. ``squares`` holds (pole, outermost ring
    radius, square) triples."""
    arena = tuple(float(v) for v in bounds)
    out = [arena]
    xmin, xmax, ymin, ymax = arena
    for c, r_ring, sq in squares:
        if xmin <= sq[0] and sq[1] <= xmax and ymin <= sq[2] and sq[3] <= ymax:
            continue
        out.append(sq)
        how = ("come closer to the arena's edge than the margin" if _disc_in_rect(c, r_ring, arena)
               else "cross the arena's edge")
        notes.append(
            f"the ring(s) around the pole at {list(c)} {how}, so the "
            f"enumeration is certified on the arena joined with the square [{sq[0]:.6g}, "
            f"{sq[1]:.6g}] x [{sq[2]:.6g}, {sq[3]:.6g}] that holds them with a margin (U is "
            "defined past the edge); the winding is taken along that union's outline and the "
            "listing holds for the whole union")
    return tuple(out)


def _undecided_note(cap: int) -> str:
    return (f"undecided-box budget max_undecided_boxes={cap} exhausted: more than {cap} "
            "undecided boxes, stopped")


def check_goal(goal) -> tuple[float, float]:
    """``goal`` as two finite floats, refused otherwise.

    Examples
    --------
    >>> check_goal([1, 2.5])
    (1.0, 2.5)
    >>> check_goal((0.0, float("inf")))
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: goal must be finite, got goal=(0.0, inf)
    """
    try:
        gx, gy = (float(v) for v in goal)
    except (TypeError, ValueError):
        raise InvalidArgument(f"goal must be (x, y), got goal={goal!r}") from None
    if not (math.isfinite(gx) and math.isfinite(gy)):
        raise InvalidArgument(f"goal must be finite, got goal={goal!r}")
    return gx, gy


def find_critical_points(scenario, goal, *, parked: Sequence[Sequence[float]] = (),
                         settings: Settings | None = None, revalidate: bool = True,
                         max_boxes: int | None = None, min_width: float = 1e-7,
                         progress: Callable[[int, float], None] | None = None
                         ) -> EquilibriumReport:
    """Every critical point of one robot's U for ``goal``, certified, with completeness proof.

    The enumeration is cached by the scenario keys it reads
    (:func:`~apfcheck.scenario.tracing.reads_cache`): the same goal, robots parked and
    budgets on a scenario equal in those keys (a re-run under a reading of ``sim.*`` only)
    give the stored report, which is what the computation would return again.

    Parameters
    ----------
    scenario
        A validated scenario; its static repellers (trees, fires where they repel) act.
    goal
        ``(x, y)``; see :func:`~apfcheck.equilibria.resolve_goal` for ``fire:K`` / ``dock``.
    parked
        Positions of stationary robots that repel (when ``potential.robots_repel``).
    settings
        Budget profile (default profile ``ci``): ``search_samples`` sets the multistart grid,
        ``max_boxes`` the boxes examined, ``max_undecided_boxes`` how many undecided boxes
        stop the paving, and ``arc_width`` the width below which a box on an arc of zeros is
        given up.  A budget that stops the paving is named, with its value, in ``notes`` and
        :attr:`EquilibriumReport.exhausted_budgets`.
    revalidate
        Re-check every reported point in 50-digit mpmath (independent implementation).
    max_boxes, min_width
        Branch-and-prune budget: total boxes (default ``settings.max_boxes``, 200,000 in the
        ``quick`` and ``ci`` profiles), and the width below which a box that cannot be
        settled is reported as undecided.
    progress
        ``progress(boxes, settled)`` during branch and prune, with the boxes examined so far
        and the fraction of the arena's area already settled (excluded, certified or left
        undecided), in [0, 1]; the last call has ``settled == 1.0``.

    Returns
    -------
    EquilibriumReport

    Raises
    ------
    InvalidArgument
        If ``goal`` is not two finite numbers, or a budget is not positive.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> rep = find_critical_points(load_scenario("paper"), (0.0, -0.5), revalidate=False)
    >>> sorted(cp.type for cp in rep.critical_points), rep.complete
    (['minimum', 'saddle', 'saddle'], True)
    >>> from apfcheck.settings import get_profile
    >>> tight = get_profile("quick").replace(max_boxes=10)
    >>> find_critical_points(load_scenario("paper"), (0.0, -0.5), settings=tight,
    ...                      revalidate=False).exhausted_budgets
    ('box budget max_boxes=10 exhausted',)
    """
    goal = check_goal(goal)
    if settings is None:
        settings = get_profile("ci")
    if not isinstance(settings, Settings):
        raise InvalidArgument(f"settings must be a Settings, got settings={settings!r}")
    if max_boxes is None:
        max_boxes = settings.max_boxes
    if max_boxes < 1 or not min_width > 0:
        raise InvalidArgument(f"max_boxes and min_width must be positive, got "
                              f"max_boxes={max_boxes!r}, min_width={min_width!r}")
    if progress is not None and not callable(progress):
        raise InvalidArgument(f"progress must be callable or None, got progress={progress!r}")
    parked = tuple((float(p[0]), float(p[1])) for p in parked)
    if progress is not None:  # a progress display wants the paving itself, not a copy
        return _enumerate(scenario, goal, parked, settings, revalidate, max_boxes, min_width,
                          progress)
    return _enumerate_cached(scenario, goal, parked, settings, revalidate, max_boxes,
                             min_width)


@reads_cache(maxsize=64)
def _enumerate_cached(scenario, goal, parked, settings, revalidate, max_boxes, min_width
                      ) -> EquilibriumReport:
    return _enumerate(scenario, goal, parked, settings, revalidate, max_boxes, min_width, None)


# --- the enumeration, stage by stage --------------------------------------------------------

@with_interval_rounding
def _enumerate(scenario, goal, parked, settings, revalidate, max_boxes, min_width, progress
               ) -> EquilibriumReport:
    """The enumeration behind :func:`find_critical_points`, in its stages: holes, rings and
    the domain, Newton candidates, the branch and prune, then the index check."""
    t0 = time.perf_counter()
    im = interval_model(scenario, parked=parked)
    bounds = scenario.arena.bounds
    limits = _Limits(max_boxes, min_width, settings.max_undecided_boxes, settings.arc_width)
    notes: list[str] = [*im.model.notes, *im.field_notes]
    if not im.c1_proved:
        notes.append("grad U is not proved continuous across the expression's switching "
                     "sets, so no critical point is certified")
    holes = _prove_holes(im, goal, notes)
    # Whether the holes lie in the domain is decided once the rings have fixed the domain;
    # the note keeps its place in the list.
    hole_note_at = len(notes)
    radial = _radial_stage(im, goal, bounds, holes, limits.arc_width)
    notes += radial.notes
    domain = _domain(bounds, radial.squares, notes)
    holes_valid = _holes_valid(im, holes, domain)
    if not holes_valid and im.groups:
        notes.insert(hole_note_at, "holes overlap, leave the arena or are missing: the index "
                     "check is off")
    zeros = _Zeros(im, goal, radial.rings, radial.arc, tuple(im.bodies), im.model.numpy,
                   im.newton_field, list(radial.points))
    n_grid = int(min(80, max(10, math.sqrt(settings.search_samples) / 5)))
    starts = start_points(bounds, im.groups, n_grid=n_grid)
    # Only a budget for proposals: 15 damped steps of at most 0.05 reach every zero from the
    # multistart grid's nearby starts, and the paving finds (Krawczyk) or leaves undecided
    # anything they miss.
    cands = newton_candidates(zeros.newton, starts, goal, bounds, iterations=15)
    failed = sum(zeros.add(p) is _Added.FAILED for p in cands)
    undecided = list(radial.undecided)
    paving = _pave(zeros, domain, holes if holes_valid else (), undecided, limits, notes,
                   progress)
    if paving.arc_boxes:
        notes.append(_arc_note(radial.arc, paving))
    if progress is not None:
        progress(paving.boxes, 1.0)
    points = sorted(zeros.points, key=lambda cp: (cp.point[0], cp.point[1]))
    indices = [cp.index for cp in points]
    index_sum = None if any(i is None for i in indices) else int(sum(indices))
    outer, boundary = _index_check(im, goal, domain, holes, holes_valid, zeros.bodies, points,
                                   bounds, notes)
    if undecided and not im.groups and im.model.repellers and any(
            r.offset == 0 for r in im.model.repellers):
        notes.append("this potential family is enclosed by codac's natural extension, which "
                     "proves no pole-free discs: boxes at the repellers' centres (poles or kinks "
                     "of the repulsion) stay undecided")
    complete = (not undecided and index_sum is not None and boundary is not None
                and index_sum == boundary and all(cp.certified for cp in points))
    failed += paving.failed_candidates
    if failed:
        # Only a hint: the branch and prune is the proof, and it either certified or left
        # undecided every box near such a candidate.
        notes.append(f"{failed} Newton candidate(s) failed the Krawczyk test "
                     "(near-duplicates or ring points); the paving settled their boxes")
    stats = {"boxes": paving.boxes, "excluded": paving.excluded, "newton_starts": len(starts),
             "multistart_grid": n_grid, "candidates": len(cands),
             "newton_in_boxes": paving.newton_tries, "arc_boxes": paving.arc_boxes,
             "min_width": min_width, "max_boxes": max_boxes,
             "seconds": round(time.perf_counter() - t0, 4)}
    report = EquilibriumReport(scenario.name, goal, tuple(points), index_sum, boundary,
                               complete, tuple(undecided), outer, tuple(holes), tuple(notes),
                               stats, domain)
    if revalidate:
        from apfcheck.equilibria.revalidate import revalidate_report

        report = revalidate_report(scenario, report, parked=parked)
    return report


@dataclass(frozen=True)
class _Limits:
    """The branch and prune's budgets: boxes examined, the width below which a box is given
    up, undecided boxes that stop it, and the width below which a box on an arc is given up."""

    max_boxes: int
    min_width: float
    max_undecided: int
    arc_width: float


def _prove_holes(im: IntervalModel, goal, notes: list[str]
                 ) -> list[tuple[tuple[float, float], float]]:
    """A proved zero-free disc ``(centre, radius)`` around each pole, with a note for each
    pole that has none."""
    holes: list[tuple[tuple[float, float], float]] = []
    for k, g in enumerate(im.groups):
        radius = prove_hole(im, k, goal)
        if radius is None:
            notes.append(f"no zero-free disc proved around the pole at {list(g.center)}")
        else:
            holes.append((g.center, radius))
    return holes


def _holes_valid(im: IntervalModel, holes, domain) -> bool:
    """Whether every pole has a hole, each lies inside a rectangle of the domain and no two
    overlap: only then does each count once in the boundary winding."""
    return len(holes) == len(im.groups) and all(
        any(_disc_in_rect(c, r, rect) for rect in domain) for c, r in holes) and all(
        math.dist(a[0], b[0]) > a[1] + b[1] for i, a in enumerate(holes) for b in holes[i + 1:])


@dataclass(frozen=True)
class _Radial:
    """What the radial stage found around the poles at the goal: the rings (critical points
    and the annuli the 1-D search settled), the intervals it left undecided (as boxes), the
    arc of zeros if any, the squares that hold the rings, and the notes."""

    points: tuple[CriticalPoint, ...] = ()
    rings: tuple[_RingRegion, ...] = ()
    undecided: tuple[Box, ...] = ()
    arc: _Arc | None = None
    squares: tuple[tuple[tuple[float, float], float, tuple[float, float, float, float]], ...] = ()
    notes: tuple[str, ...] = ()


def _radial_stage(im: IntervalModel, goal, bounds, holes, arc_width: float) -> _Radial:
    """The rings around every pole at the goal: a pole there makes U radial until the next
    repeller reaches in."""
    parts = []
    for k, g in enumerate(im.groups):
        if math.dist(g.center, goal) > 0 or g.offset > 0:
            continue
        hole = next((r for c, r in holes if c == g.center), None)
        if hole is not None:
            parts.append(_radial_pole(im, k, goal, hole, bounds, arc_width))
    arcs = [p.arc for p in parts if p.arc is not None]
    return _Radial(tuple(cp for p in parts for cp in p.points),
                   tuple(r for p in parts for r in p.rings),
                   tuple(b for p in parts for b in p.undecided),
                   arcs[-1] if arcs else None,
                   tuple(s for p in parts for s in p.squares),
                   tuple(n for p in parts for n in p.notes))


def _radial_pole(im: IntervalModel, k: int, goal, hole: float, bounds, arc_width: float
                 ) -> _Radial:
    """Rings of critical points around group ``k``'s pole (at the goal, with proved hole
    radius ``hole``), out to the nearest other repeller's reach, and the arc of zeros where a
    circle ``U'(r) = 0`` is only partly free of the other repellers."""
    xmin, xmax, ymin, ymax = bounds
    g = im.groups[k]
    others = tuple((o.center, o.offset + max(o.rho0)) for j, o in enumerate(im.groups) if j != k)
    f1, f2 = radial_functions(im, k)
    far = math.hypot(xmax - xmin, ymax - ymin)
    radii = [(lo + hi) / 2 for lo, hi, _ in ring_roots(f1, f2, hole, far)[0]]
    free = _free_arc_points(g.center, others, radii)
    reach = min((math.dist(g.center, o.center) - o.offset - max(o.rho0)
                 for j, o in enumerate(im.groups) if j != k), default=math.inf)
    r_out = min(reach, far) * (1 - 1e-9)
    edge_r = [r for r in radii if hole < r < r_out and r_out - r < arc_width]
    arc = None
    if free is not None or edge_r:
        edge = (np.concatenate([_circle(g.center, r) for r in edge_r]) if edge_r
                else np.zeros((0, 2)))
        arc = _Arc(g.center, hole, f1, np.zeros((0, 2)) if free is None else free,
                   edge, 2 * np.pi * max(edge_r, default=0.0) / _ARC_SAMPLES)
    if r_out <= hole:
        return _Radial(arc=arc)
    roots, bad = ring_roots(f1, f2, hole, r_out)
    points, notes = [], []
    for lo, hi, kind in roots:
        r = (lo + hi) / 2
        p = (g.center[0] + r, g.center[1])
        d2 = f2.eval(_NATURAL, codac.IntervalVector([[lo, hi]])).mid()
        points.append(CriticalPoint(
            p, "degenerate", float(im.model.numpy.value(np.array(p), np.array(goal))),
            (float(d2), 0.0), True, _disc_box(g.center, hi), index=0,
            on_switching_circle=any(lo <= r0 <= hi for r0 in g.rho0),
            ring=Ring(g.center, r, (lo, hi), kind)))
        notes.append(f"U is radial around the pole at {list(g.center)} out to r = "
                     f"{r_out:.4g}: a circle of {kind}s at r = {r:.10g}")
    squares = ()
    if roots:
        outermost = max(hi for _, hi, _ in roots)
        squares = ((g.center, outermost, _ring_square(g.center, outermost, r_out)),)
    return _Radial(tuple(points), (_RingRegion(g.center, hole, r_out),),
                   tuple(_disc_box(g.center, hi) for _, hi in bad), arc, squares, tuple(notes))


class _Added(enum.Enum):
    """What became of a Newton candidate offered to :meth:`_Zeros.add`."""

    ADDED = "added"
    SKIPPED = "skipped"  # already certified, on a ring or an arc, or inside a body
    FAILED = "failed"    # no box around it passed the Krawczyk test


@dataclass(frozen=True, eq=False)
class _Zeros:
    """The zeros of grad U certified so far, and what a new candidate must stay clear of.

    ``points`` starts with the rings' points; each certified zero adds its point, its
    uniqueness box to ``certified_boxes``, its Krawczyk box to ``zero_boxes`` and, when the
    Newton map's Jacobian there is invertible, an anchor ``(p, Krawczyk box, inverse)`` for
    :func:`_excluded_near_zero`.
    """

    im: IntervalModel
    goal: tuple[float, float]
    rings: tuple[_RingRegion, ...]
    arc: _Arc | None
    bodies: tuple[tuple[tuple[float, float], float], ...]
    f: Any       # the numpy model of U: reported values and Hessians
    newton: Any  # grad U, or the map the model certifies on
    points: list[CriticalPoint]
    certified_boxes: list[Box] = field(default_factory=list)
    zero_boxes: list[Box] = field(default_factory=list)
    anchors: list[tuple[np.ndarray, Box, np.ndarray]] = field(default_factory=list)

    def in_ring(self, b: Box) -> bool:
        """Whether the box lies in an annulus the radial stage settled."""
        for ring in self.rings:
            lo, hi = _box_dist_range(b, ring.center)
            if lo >= ring.r_in and hi <= ring.r_out:
                return True
        return False

    def add(self, p: np.ndarray) -> _Added:
        """Certify the zero near Newton point ``p`` and record it, unless it is known or
        cannot be isolated."""
        at = ((p[0], p[0]), (p[1], p[1]))
        if any(_inside_box(at, b) for b in self.certified_boxes) or self.in_ring(at):
            return _Added.SKIPPED
        near = ((p[0] - 5e-4, p[0] + 5e-4), (p[1] - 5e-4, p[1] + 5e-4))
        if self.arc is not None and self.arc.holds_zeros(near) is not None:
            return _Added.SKIPPED  # a point of an arc of zeros: no Krawczyk test can isolate it
        # A zero of the formula inside a body (surface distance, rho < 0) is not in the domain.
        if any(math.dist(p, c) <= off for c, off in self.bodies):
            return _Added.SKIPPED
        res = _certify_point(self.im, p, self.goal, r_max=0.05)
        if res is None:
            return _Added.FAILED
        small, big = res
        kind, index = classify_zero(self.im, small, self.goal)
        goal = np.asarray(self.goal)
        h = self.f.hessian(p, goal)
        eig = np.linalg.eigvalsh(0.5 * (h + h.T))
        self.points.append(CriticalPoint(
            (float(p[0]), float(p[1])), kind, float(self.f.value(p, goal)),
            (float(eig[0]), float(eig[1])),
            self.im.c1_proved and kind in ("minimum", "saddle", "maximum"), small,
            index=index, on_switching_circle=_on_circle(self.im, small)))
        self.certified_boxes.append(big)
        self.zero_boxes.append(small)
        try:
            self.anchors.append((p.copy(), small, np.linalg.inv(
                h if self.newton is self.f else self.newton.hessian(p, goal))))
        except np.linalg.LinAlgError:
            pass
        return _Added.ADDED


class _Fate(enum.Enum):
    """What the branch and prune does with one box."""

    SETTLED = "settled"      # in a certified box, a settled annulus, a hole or a body
    EXCLUDED = "excluded"    # proved to hold no zero
    ON_ARC = "on arc"        # on an arc of zeros: undecided
    UNDECIDED = "undecided"  # narrower than min_width and not settled
    SPLIT = "split"          # replaced by ``boxes``
    AGAIN = "again"          # a zero found in it was certified: examined again


@dataclass(frozen=True)
class _Step:
    """The fate of one box, the boxes to push, the distance range to the pole for a box on
    an arc, and whether a Krawczyk test was run in it and a candidate from it failed."""

    fate: _Fate
    boxes: tuple[Box, ...] = ()
    span: tuple[float, float] | None = None
    newton: bool = False
    failed: bool = False


@dataclass(frozen=True)
class _Paving:
    """Counts of the branch and prune: boxes examined and excluded, boxes left undecided on
    an arc and their distance range to the pole, Krawczyk tests in small boxes, and Newton
    points from them that failed."""

    boxes: int
    excluded: int
    arc_boxes: int
    arc_span: tuple[float, float]
    newton_tries: int
    failed_candidates: int


def _area(boxes) -> float:
    return sum((q[0][1] - q[0][0]) * (q[1][1] - q[1][0]) for q in boxes)


def _pave(zeros: _Zeros, domain, holes, undecided: list[Box], limits: _Limits,
          notes: list[str], progress) -> _Paving:
    """Branch and prune over the domain's cells: every box is settled, excluded, split, or
    added to ``undecided``, until the stack is empty or a budget (named in ``notes``) stops
    it. ``holes`` are the proved holes, or none when they are not valid."""
    stack: list[Box] = domain_cells(domain)[::-1]  # the arena is popped first
    area = _area(stack)
    n_boxes = n_excluded = arc_boxes = newton_tries = failed = 0
    arc_span = (math.inf, -math.inf)
    while stack:
        b = stack.pop()
        n_boxes += 1
        if progress is not None and n_boxes % 256 == 0:
            # Every box popped is settled or split, so what is left is the stack plus b.
            progress(n_boxes, max(0.0, 1.0 - (_area(stack) + _area([b])) / area))
        if n_boxes > limits.max_boxes:
            undecided.append(b)
            undecided.extend(stack)
            notes.append(f"box budget max_boxes={limits.max_boxes} exhausted")
            break
        step = _examine(zeros, b, holes, limits)
        newton_tries += step.newton
        failed += step.failed
        if step.fate is _Fate.EXCLUDED:
            n_excluded += 1
        elif step.fate in (_Fate.SPLIT, _Fate.AGAIN):
            stack += step.boxes
        elif step.fate in (_Fate.ON_ARC, _Fate.UNDECIDED):
            undecided.append(b)
            if step.fate is _Fate.ON_ARC:
                arc_boxes += 1
                arc_span = (min(arc_span[0], step.span[0]), max(arc_span[1], step.span[1]))
            if len(undecided) > limits.max_undecided:
                notes.append(_undecided_note(limits.max_undecided))
                undecided.extend(stack)
                break
    return _Paving(n_boxes, n_excluded, arc_boxes, arc_span, newton_tries, failed)


_SETTLED = _Step(_Fate.SETTLED)
_EXCLUDED = _Step(_Fate.EXCLUDED)


def _examine(z: _Zeros, b: Box, holes, limits: _Limits) -> _Step:
    """One box of the paving: settled already, excluded by a test, on an arc, holding a zero
    the multistart missed (certified, then examined again), undecided, or split."""
    if any(_inside_box(b, cb) for cb in z.certified_boxes) or z.in_ring(b):
        return _SETTLED
    if any(_inside_disc(b, c, r) for c, r in holes):
        return _SETTLED
    if any(_inside_disc(b, c, off) for c, off in z.bodies):
        return _SETTLED  # inside a body (surface distance): not part of the domain
    holder = next((k for k, zb in enumerate(z.zero_boxes) if _inside_box(zb, b)), None)
    if holder is not None:
        return _around_zero(b, z.certified_boxes[holder], limits.min_width)
    im, goal = z.im, z.goal
    if _excluded(im, b, goal):
        return _EXCLUDED
    w = max(b[0][1] - b[0][0], b[1][1] - b[1][0])
    mid = ((b[0][0] + b[0][1]) / 2, (b[1][0] + b[1][1]) / 2)
    if any(math.dist(mid, a[0]) < 0.05 and w < 0.05
           and _excluded_near_zero(im, b, goal, a[1], a[2]) for a in z.anchors):
        return _EXCLUDED
    if z.arc is not None and w < limits.arc_width:
        span = z.arc.holds_zeros(b)
        if span is not None:
            return _Step(_Fate.ON_ARC, span=span)
    newton = failed = False
    # Next to a known zero Krawczyk fails anyway (the box would hold it or nearly so).
    if w < 0.01 and not any(math.dist(mid, a[0]) < 4 * w for a in z.anchors):
        # A small box the exclusion tests cannot settle: either it holds a zero the
        # multistart missed, or Krawczyk proves it holds none.
        newton = True
        status, kbox = krawczyk(im, b, goal)
        if status is Krawczyk.NONE:
            return _Step(_Fate.EXCLUDED, newton=True)
        if status is Krawczyk.UNIQUE:
            m = np.array([(kbox[0][0] + kbox[0][1]) / 2, (kbox[1][0] + kbox[1][1]) / 2])
            p = newton_refine(z.newton, m[None, :], goal, iterations=8, max_step=w)[0]
            added = z.add(p)
            if added is _Added.ADDED:
                return _Step(_Fate.AGAIN, (b,), newton=True)
            failed = added is _Added.FAILED
    if w < limits.min_width:
        # The Cartesian enclosure is the last resort before giving the box up as undecided.
        fate = _Fate.EXCLUDED if _excluded_cartesian(im, b, goal) else _Fate.UNDECIDED
        return _Step(fate, newton=newton, failed=failed)
    return _Step(_Fate.SPLIT, _halves(b), newton=newton, failed=failed)


def _around_zero(b: Box, big: Box, min_width: float) -> _Step:
    """A box holding a certified zero's Krawczyk box, whose uniqueness box is ``big``: no
    exclusion test can settle it, so it is split without trying.

    Once it is at most four widths of ``big``, it is cut along ``big``'s edges: the piece
    inside is settled, and the others keep their distance from the zero, so the exclusion
    tests reach them without halving down to its size."""
    w = max(b[0][1] - b[0][0], b[1][1] - b[1][0])
    if w <= 4 * (big[0][1] - big[0][0]):
        xs = sorted({b[0][0], b[0][1], *(v for v in big[0] if b[0][0] < v < b[0][1])})
        ys = sorted({b[1][0], b[1][1], *(v for v in big[1] if b[1][0] < v < b[1][1])})
        if len(xs) > 2 or len(ys) > 2:
            return _Step(_Fate.SPLIT, tuple(((x0, x1), (y0, y1))
                                            for x0, x1 in itertools.pairwise(xs)
                                            for y0, y1 in itertools.pairwise(ys)))
    if w < min_width:
        return _Step(_Fate.UNDECIDED)
    return _Step(_Fate.SPLIT, _halves(b))


def _halves(b: Box) -> tuple[Box, Box]:
    """The box cut across its longer side (x on a tie), the upper half first (popped last)."""
    if b[0][1] - b[0][0] >= b[1][1] - b[1][0]:
        m = (b[0][0] + b[0][1]) / 2
        return ((m, b[0][1]), b[1]), ((b[0][0], m), b[1])
    m = (b[1][0] + b[1][1]) / 2
    return (b[0], (m, b[1][1])), (b[0], (b[1][0], m))


def _arc_note(arc: _Arc, paving: _Paving) -> str:
    lo, hi = paving.arc_span
    return (f"U is radial around the pole at the goal {list(arc.center)} where no other "
            f"repeller reaches, and U'(r) may vanish there at r in [{lo:.6g}, {hi:.6g}]: an "
            "arc of degenerate critical points (a continuum), or a ring where it meets "
            f"another repeller's reach; {paving.arc_boxes} box(es) on it left undecided")


def _index_check(im: IntervalModel, goal, domain, holes, holes_valid: bool, bodies, points,
                 bounds, notes: list[str]) -> tuple[int | None, int | None]:
    """The winding of grad U along the domain's outline, and the boundary winding the index
    sum must equal (minus one per proved hole and the winding around each body); None where
    it could not be certified, with a note."""
    outer = domain_winding(im, goal, domain)
    if outer is None:
        crossing = [cp for cp in points if cp.ring is not None and not any(
            _disc_in_rect(cp.ring.center, cp.ring.radius, rect) for rect in domain)]
        where = "arena boundary" if len(domain) == 1 else "boundary of the domain"
        notes.append(f"the winding along the {where} could not be certified"
                     + (f": a ring of critical points crosses the {where}, so grad U "
                        "vanishes on it" if crossing else ""))
        return None, None
    if im.groups and not holes_valid:
        return outer, None
    boundary = outer - hole_winding() * len(holes)
    if not im.groups and bodies:
        boundary = _body_windings(im, goal, bodies, points, bounds, boundary, notes)
    return outer, boundary
