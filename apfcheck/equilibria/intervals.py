"""Interval enclosures of grad U and its Hessian, compiled from the SymPy model into codac.

This module owns the translation of :class:`~apfcheck.potential.PotentialModel`'s gradient and
Hessian into codac ``AnalyticFunction`` objects, and the radial bound that proves a box near a
pole holds no critical point. It does no searching and no bookkeeping (see ``certify.py``).

Two facts shape it:

* ``Piecewise((inner, rho <= rho0), (0, True))`` becomes ``chi(rho - rho0, inner, 0)``; on a box
  that straddles the switching circle codac returns the interval hull of both branches, which
  is what a C^1 function with a jumping Hessian needs.
* Every evaluation uses ``EvalMode.NATURAL``. codac's centred form treats ``chi`` as smooth and
  returned an enclosure that misses the true range of a discontinuous ``chi`` in our tests, so
  it is unsound for the Hessian.

Constants enter as ``Interval(p) / Interval(q)``, an enclosure of the exact rational the
scenario file shows, so no decimal is silently rounded.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import ClassVar

import numpy as np
import sympy as sp

from apfcheck.analysis.radial import radial_profile
from apfcheck.equilibria._codac import codac, interval_class, with_interval_rounding
from apfcheck.errors import InvalidArgument
from apfcheck.potential import PotentialModel, exact
from apfcheck.potential.translate import Translator

__all__ = ["CartesianIntervalModel", "IntervalModel", "RepellerGroup", "compile_function",
           "exact_interval", "interval_model_for", "sympy_to_codac", "uses_radial_model"]

_NATURAL = codac.EvalMode.NATURAL
_INF = math.inf


def exact_interval(value: sp.Expr) -> codac.Interval:
    """An enclosure of the exact rational ``value``: ``Interval(p) / Interval(q)``.

    Call it inside :func:`~apfcheck.equilibria._codac.interval_rounding`, as every codac call.

    Examples
    --------
    >>> from apfcheck.equilibria._codac import interval_rounding
    >>> with interval_rounding():
    ...     i = exact_interval(sp.Rational(1, 10))
    ...     print(i.lb() <= 0.1 <= i.ub(), i.diam() < 1e-16)
    True True
    """
    value = sp.nsimplify(value) if not isinstance(value, sp.Rational) else value
    if isinstance(value, sp.Integer):
        return codac.Interval(float(int(value)))
    if isinstance(value, sp.Rational):
        return codac.Interval(float(value.p)) / codac.Interval(float(value.q))
    raise InvalidArgument(f"cannot enclose constant {value} exactly")


# log is left out on purpose: codac 2.1.2's log expression crashes the interpreter.
_UNARY = {sp.exp: codac.exp, sp.sin: codac.sin, sp.cos: codac.cos, sp.tanh: codac.tanh}


def _power(base, n: int):
    if n == 1:
        return base
    if n == 2:
        return codac.sqr(base)
    return codac.pow(base, n)


def _switch(cond: sp.Basic, rec):
    """A codac expression that is <= 0 exactly where ``cond`` holds (up to its boundary)."""
    if isinstance(cond, sp.LessThan | sp.StrictLessThan):
        return rec(cond.lhs - cond.rhs)
    if isinstance(cond, sp.GreaterThan | sp.StrictGreaterThan):
        return rec(cond.rhs - cond.lhs)
    if isinstance(cond, sp.And | sp.Or):
        # All switches <= 0 iff their max is; some iff their min is.
        fold = codac.max if isinstance(cond, sp.And) else codac.min
        parts = [_switch(c, rec) for c in cond.args]
        out = parts[0]
        for p in parts[1:]:
            out = fold(out, p)
        return out
    raise InvalidArgument(f"cannot translate condition {cond} to codac")


class _Codac(Translator):
    """The codac back end of :class:`~apfcheck.potential.translate.Translator`."""

    target = "codac"
    unary: ClassVar[dict] = {sp.Abs: codac.abs, **_UNARY}
    fmin, fmax = staticmethod(codac.min), staticmethod(codac.max)

    def number(self, expr: sp.Number):
        return codac.ScalarExpr(exact_interval(expr))

    def node(self, expr: sp.Basic):
        if isinstance(expr, sp.Pow):
            return self._pow(expr)
        if isinstance(expr, sp.Piecewise) and len(expr.args) > 2:
            # Nested from the first branch on: chi(c1, v1, Piecewise(rest)).
            return self(sp.Piecewise(expr.args[0], (sp.Piecewise(*expr.args[1:]), True)))
        if isinstance(expr, sp.Piecewise):
            (value, cond), (default, last) = expr.args[0], expr.args[-1]
            if len(expr.args) != 2 or last is not sp.true:
                raise InvalidArgument(f"cannot translate Piecewise {expr} to codac")
            return codac.chi(_switch(cond, self), self(value), self(default))
        if isinstance(expr, sp.Heaviside):
            # 1 for s > 0, 0 for s < 0, H(0) at 0; [0, 1] on a box across the switch.
            s = self(expr.args[0])
            at_zero = exact_interval(expr.args[1] if len(expr.args) > 1 else sp.Rational(1, 2))
            return codac.chi(s, codac.chi(-s, codac.ScalarExpr(at_zero),
                                          codac.ScalarExpr(codac.Interval(0.0))),
                             codac.ScalarExpr(codac.Interval(1.0)))
        if isinstance(expr, sp.DiracDelta):
            # Zero off its switching set, a set of measure zero; the Clarke Jacobian that
            # Krawczyk's test needs of a C^1 gradient is the hull of the limits from either side.
            return codac.ScalarExpr(codac.Interval(0.0))
        if isinstance(expr, sp.sign):
            return codac.sign(self(expr.args[0]))
        return None

    def _pow(self, expr: sp.Pow):
        base, e = expr.args
        if base is sp.E:
            return codac.exp(self(e))
        if not e.is_Rational:
            raise InvalidArgument(f"cannot translate power {expr} to codac")
        if e.q not in (1, 2):
            # x^(p/q) = exp((p/q) log x) is undefined for x <= 0 as in SymPy; codac's pow
            # with an interval exponent encloses it on x > 0.
            return codac.pow(self(base), codac.ScalarExpr(exact_interval(e)))
        b = self(base)
        if e.q == 2:
            b = codac.sqrt(b)
        out = _power(b, abs(int(e.p)))
        if e < 0:
            out = codac.ScalarExpr(codac.Interval(1.0)) / out
        return out


@with_interval_rounding
def sympy_to_codac(expr: sp.Basic, mapping: dict, _cache: dict | None = None):
    """Translate a SymPy expression node by node into a codac scalar expression.

    Supports sums, products, integer and half-integer powers, and ``Piecewise`` whose
    conditions are comparisons joined by ``&`` or ``|``, which becomes ``chi``. ``Heaviside``
    and ``sign`` become ``chi`` and ``sign``; ``DiracDelta`` becomes 0 (its value off its
    switching set, all a pointwise or Clarke enclosure needs).

    Examples
    --------
    >>> from apfcheck.equilibria._codac import interval_rounding
    >>> x = sp.Symbol("x")
    >>> with interval_rounding():
    ...     X = codac.VectorVar(1)
    ...     f = codac.AnalyticFunction([X], sympy_to_codac(
    ...         sp.Piecewise((x**2, x <= 1), (0, True)), {x: X[0]}))
    ...     print(f.eval(codac.EvalMode.NATURAL, codac.IntervalVector([[0.5, 2]])))
    [0, 4]
    """
    return _Codac(mapping, _cache)(expr)


@with_interval_rounding
def compile_function(exprs: Sequence[sp.Expr], inputs: Sequence[Sequence[sp.Symbol]]
                     ) -> codac.AnalyticFunction:
    """One codac function of several vector arguments, translated by :func:`sympy_to_codac`.

    Each entry of ``inputs`` is a tuple of SymPy symbols that becomes one codac ``VectorVar``
    argument, in order: position and goal as usual, and any further interval inputs (such as
    a parameter box, :mod:`apfcheck.sweep.region`) next to them. The function returns the
    vector of ``exprs`` (a scalar for one expression). Every symbol of ``exprs`` must be an
    input; numbers enter as exact enclosures, as everywhere in this module.

    Examples
    --------
    >>> from apfcheck.equilibria._codac import interval_rounding
    >>> x, k = sp.symbols("x k", real=True)
    >>> f = compile_function([k * x**2], [(x,), (k,)])
    >>> with interval_rounding():
    ...     print(f.eval(codac.EvalMode.NATURAL, codac.IntervalVector([[1, 2]]),
    ...                  codac.IntervalVector([[3, 4]])))
    [3, 16]
    """
    variables = [codac.VectorVar(len(group)) for group in inputs]
    mapping = {s: v[i] for group, v in zip(inputs, variables, strict=True)
               for i, s in enumerate(group)}
    cache: dict = {}
    comps = [sympy_to_codac(sp.sympify(e), mapping, cache) for e in exprs]
    return codac.AnalyticFunction(variables, comps[0] if len(comps) == 1 else codac.vec(*comps))


@dataclass(frozen=True)
class RepellerGroup:
    """Repellers sharing one centre and one offset (a fire repels once per radius).

    Their gradients all point along the same ``e_r``, so near the shared pole they add up
    instead of competing, which the radial bound uses.
    """

    center: tuple[float, float]
    offset: float
    rho0: tuple[float, ...]
    members: tuple[int, ...]


@interval_class
@dataclass(frozen=True, eq=False)
class IntervalModel:
    """codac enclosures of one robot's grad U, Hessian and radial bounds, for any goal.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> im = IntervalModel.from_scenario(load_scenario("paper"))
    >>> g = im.gradient(((0.6, 0.7), (0.6, 0.7)), (0.0, 0.0))
    >>> g[0].lb() > 0 and g[1].lb() > 0
    True
    """

    model: PotentialModel
    k_att: float

    @classmethod
    def from_scenario(cls, scenario, *, parked: Sequence[Sequence[float]] = ()) -> IntervalModel:
        """Build the enclosures for ``scenario``'s static repellers (and ``parked`` robots)."""
        model = PotentialModel.from_scenario(scenario, parked=parked)
        return cls(model, float(model.k_att))

    @cached_property
    def _vars(self):
        return codac.VectorVar(2), codac.VectorVar(2), codac.VectorVar(2)

    @cached_property
    def _mapping(self) -> dict:
        x, g, _ = self._vars
        sx, sy, sgx, sgy = self.model.symbols
        return {sx: x[0], sy: x[1], sgx: g[0], sgy: g[1]}

    @cached_property
    def _gradient_exprs(self) -> list[sp.Expr]:
        """The SymPy components of grad U that the gradient enclosures translate."""
        return list(self.model.gradient)

    def _position_goal_function(self, exprs) -> codac.AnalyticFunction:
        """``(q, goal) -> exprs`` as one codac function (shared subexpressions translated
        once)."""
        x, g, _ = self._vars
        cache: dict = {}
        comps = [sympy_to_codac(e, self._mapping, cache) for e in exprs]
        return codac.AnalyticFunction([x, g], codac.vec(*comps))

    @cached_property
    def gradient_function(self) -> codac.AnalyticFunction:
        """``(q, goal) -> grad U`` as a codac function."""
        return self._position_goal_function(self._gradient_exprs)

    @cached_property
    def attraction_norm_function(self) -> codac.AnalyticFunction:
        """``(q, goal) -> |grad U_att|``, from the SymPy attraction of the chosen family."""
        x, g, _ = self._vars
        sx, sy, _, _ = self.model.symbols
        cache: dict = {}
        gx, gy = (sympy_to_codac(sp.diff(self.model.attractive, v), self._mapping, cache)
                  for v in (sx, sy))
        return codac.AnalyticFunction([x, g], codac.sqrt(codac.sqr(gx) + codac.sqr(gy)))

    def attraction_gradient_norm(self, bounds, goal) -> codac.Interval:
        """Certified enclosure of ``|grad U_att|`` over the box (the attraction's pull).

        Examples
        --------
        >>> from apfcheck.scenario import load_scenario
        >>> im = IntervalModel.from_scenario(load_scenario("paper"))
        >>> b = im.attraction_gradient_norm(((0.3, 0.3), (0.4, 0.4)), (0.0, 0.0))
        >>> b.lb() <= 0.5 <= b.ub()
        True
        """
        return self.attraction_norm_function.eval(_NATURAL, self.box(bounds), self.point(goal))

    @cached_property
    def directional_function(self) -> codac.AnalyticFunction:
        """``(q, goal, d) -> d . grad U``; one expression, so codac keeps the correlation."""
        x, g, d = self._vars
        cache: dict = {}
        gx, gy = (sympy_to_codac(e, self._mapping, cache) for e in self._gradient_exprs)
        return codac.AnalyticFunction([x, g, d], d[0] * gx + d[1] * gy)

    @cached_property
    def group_gradient_functions(self) -> tuple[codac.AnalyticFunction, ...]:
        """One codac function ``q -> grad (sum of the group's repulsive terms)`` per group,
        from the SymPy terms, so a box only pays for the repellers that reach it."""
        x, _, _ = self._vars
        sx, sy, _, _ = self.model.symbols
        out = []
        for group in self.groups:
            expr = sp.Add(*(self.model.repulsive_terms[i] for i in group.members))
            cache: dict = {}
            comps = [sympy_to_codac(sp.diff(expr, v), self._mapping, cache) for v in (sx, sy)]
            out.append(codac.AnalyticFunction([x], codac.vec(*comps)))
        return tuple(out)

    def near_gradient(self, bounds, goal) -> tuple[codac.Interval, codac.Interval] | None:
        """Cartesian codac enclosure of grad U over the box, summing only the groups whose
        influence disc meets the box (the others are exactly zero there)."""
        X = self.box(bounds)
        k = codac.Interval(self.k_att)
        gx = k * (X[0] - codac.Interval(goal[0]))
        gy = k * (X[1] - codac.Interval(goal[1]))
        (xlo, xhi), (ylo, yhi) = bounds
        for group, fn in zip(self.groups, self.group_gradient_functions, strict=True):
            cx, cy = group.center
            near = math.hypot(max(xlo - cx, 0.0, cx - xhi), max(ylo - cy, 0.0, cy - yhi))
            if near - group.offset > max(group.rho0) * (1 + 1e-9) + 1e-12:
                continue
            v = fn.eval(_NATURAL, X)
            gx, gy = gx + v[0], gy + v[1]
        return gx, gy

    @cached_property
    def hessian_function(self) -> codac.AnalyticFunction:
        """``(q, goal) -> (H_xx, H_xy, H_yx, H_yy)``, hull of both branches on the circles."""
        return self._position_goal_function(self.model.hessian)

    @property
    def bodies(self) -> tuple[tuple[tuple[float, float], float], ...]:
        """Discs ``(centre, radius)`` outside the domain (bodies in surface mode)."""
        return tuple((g.center, g.offset) for g in self.groups if g.offset > 0)

    c1_proved = True  # eq. (2) is C^1 at rho0 (its value and slope vanish there)
    #: Notes for the report when the enclosures are of a positive multiple of grad U rather
    #: than grad U itself (:mod:`apfcheck.equilibria.scale_free`); none here.
    field_notes: ClassVar[tuple[str, ...]] = ()

    @property
    def newton_field(self):
        """What the Newton proposals run on: ``.gradient`` and ``.hessian`` of grad U here
        (the numpy model); a scale-free model substitutes its own map."""
        return self.model.numpy

    @cached_property
    def groups(self) -> tuple[RepellerGroup, ...]:
        """Repellers grouped by (centre, offset)."""
        found: dict[tuple, list[int]] = {}
        for i, r in enumerate(self.model.repellers):
            found.setdefault((tuple(r.center), r.offset), []).append(i)
        return tuple(RepellerGroup(c, off, tuple(self.model.repellers[i].rho0 for i in idx),
                                   tuple(idx)) for (c, off), idx in found.items())

    def _per_radius(self, expr: sp.Expr) -> dict:
        """One codac function of rho per influence radius for a radial-profile expression."""
        p = radial_profile()
        rho = codac.VectorVar(1)
        out = {}
        for r in self.model.repellers:
            if r.rho0 in out:
                continue
            e = expr.subs({p.k_rep: self.model.k_rep, p.rho0: exact(r.rho0)})
            out[r.rho0] = codac.AnalyticFunction([rho], sympy_to_codac(e, {p.rho: rho[0]}))
        return out

    @cached_property
    def _dphi(self):
        # phi'(rho) of eq. (2)'s inner branch, from the SymPy profile; phi' is increasing on
        # (0, rho0] (apfcheck.analysis.radial proves it), so its range over [a, b] is
        # [phi'(a), phi'(b)].
        return self._per_radius(radial_profile().dphi)

    @cached_property
    def _d2phi(self):
        # phi''(rho) of eq. (2)'s inner branch.
        return self._per_radius(radial_profile().d2phi)

    @cached_property
    def _group_endpoint_functions(self) -> tuple[codac.AnalyticFunction, ...]:
        # Per group, ``(a, b) -> (phi_i'(a), phi_i'(b), phi_i''(a), phi_i''(b)) for each member
        # i``: one codac call gives every endpoint value the monotone ranges below need,
        # instead of one call per member and endpoint.
        p = radial_profile()
        ab = codac.VectorVar(2)
        out = []
        for group in self.groups:
            comps = []
            for i in group.members:
                r0 = exact(self.model.repellers[i].rho0)
                for e in (p.dphi, p.d2phi):
                    e = e.subs({p.k_rep: self.model.k_rep, p.rho0: r0})
                    comps += [sympy_to_codac(e, {p.rho: ab[0]}),
                              sympy_to_codac(e, {p.rho: ab[1]})]
            out.append(codac.AnalyticFunction([ab], codac.vec(*comps)))
        return tuple(out)

    def _group_ranges(self, k: int, rho: codac.Interval, *, second: bool = False):
        """Enclosures of the group's summed phi' (and phi'' when ``second``) over ``rho``.

        Same clipping as :meth:`_dphi_range` and :meth:`_d2phi_range`, member by member, but
        with endpoint values from one call. phi' increases and phi'' decreases on (0, rho0]
        (:func:`apfcheck.analysis.radial.monotonicity_certificate`), so each range is spanned
        by its end values. The members' ranges are added in interval arithmetic.
        """
        group = self.groups[k]
        a, b = rho.lb(), rho.ub()
        if a <= 0:
            d1 = codac.Interval(0.0)
            d2 = codac.Interval(0.0)
            for i in group.members:
                r0 = self.model.repellers[i].rho0
                lo, hi = self._dphi_range(r0, rho)
                d1 = d1 + codac.Interval(lo, hi)
                if second:
                    d2 = d2 + self._d2phi_range(r0, rho)
            return d1, d2
        v = self._group_endpoint_functions[k].eval(
            _NATURAL, codac.IntervalVector([[a, a], [b, b]]))
        if v.is_unbounded() or v.is_empty():
            return self._group_ranges(k, codac.Interval(-1.0, b), second=second)
        d1 = codac.Interval(0.0)
        d2 = codac.Interval(0.0)
        for n, i in enumerate(group.members):
            r0 = self.model.repellers[i].rho0
            if a >= r0:
                continue
            if b >= r0:
                d1 = d1 + codac.Interval(v[4 * n].lb(), 0.0)
                if second:
                    d2 = d2 + (codac.Interval(0.0, v[4 * n + 2].ub()))
            else:
                d1 = d1 + codac.Interval(v[4 * n].lb(), min(v[4 * n + 1].ub(), 0.0))
                if second:
                    d2 = d2 + codac.Interval(v[4 * n + 3].lb(), v[4 * n + 2].ub())
        return d1, d2

    def _d2phi_range(self, rho0: float, rho: codac.Interval) -> codac.Interval:
        """Enclosure of phi'' over ``rho`` within the domain; the hull with 0 (the outer
        branch) when ``rho`` reaches past rho0, unbounded when it reaches the pole."""
        a, b = rho.lb(), rho.ub()
        if a >= rho0:
            return codac.Interval(0.0)
        if a <= 0:
            return codac.Interval(-_INF, _INF)
        inner = self._d2phi[rho0].eval(_NATURAL, codac.IntervalVector([[a, min(b, rho0)]]))
        return inner | codac.Interval(0.0) if b >= rho0 else inner

    def _dphi_range(self, rho0: float, rho: codac.Interval) -> tuple[float, float]:
        """Enclosure (lo, hi) of phi' over ``rho`` intersected with rho > 0; phi' = 0 past rho0."""
        a, b = rho.lb(), rho.ub()
        if a >= rho0:
            return 0.0, 0.0
        f = self._dphi[rho0]
        lo = -_INF if a <= 0 else f.eval(_NATURAL, codac.IntervalVector([[a, a]])).lb()
        hi = 0.0 if b >= rho0 else f.eval(_NATURAL, codac.IntervalVector([[b, b]])).ub()
        return lo, min(hi, 0.0)

    @staticmethod
    def box(bounds) -> codac.IntervalVector:
        """``((xlo, xhi), (ylo, yhi))`` as a codac box."""
        (xlo, xhi), (ylo, yhi) = bounds
        return codac.IntervalVector([[xlo, xhi], [ylo, yhi]])

    @staticmethod
    def point(goal) -> codac.IntervalVector:
        """A goal or point as a degenerate box."""
        return codac.IntervalVector([[goal[0], goal[0]], [goal[1], goal[1]]])

    def gradient(self, bounds, goal) -> codac.IntervalVector:
        """Enclosure of grad U over the box ``bounds`` (unbounded where it meets a pole)."""
        return self.gradient_function.eval(_NATURAL, self.box(bounds), self.point(goal))

    def directional(self, bounds, goal, d) -> codac.Interval:
        """Enclosure of ``d . grad U`` over the box."""
        return self.directional_function.eval(_NATURAL, self.box(bounds), self.point(goal),
                                              self.point(d))

    def hessian(self, bounds, goal) -> list[list[codac.Interval]]:
        """Enclosure of the (generalised) Hessian over the box, as a 2x2 list of Intervals:
        the intersection of codac's Cartesian enclosure and :meth:`polar_hessian` (both
        contain the true range, so their intersection does)."""
        h = self.hessian_function.eval(_NATURAL, self.box(bounds), self.point(goal))
        p = self.polar_hessian(bounds, goal)
        cart = [[h[0], h[1]], [h[2], h[3]]]
        return [[cart[i][j] & p[i][j] for j in range(2)] for i in range(2)]

    @cached_property
    def _exact_groups(self) -> dict:
        out = {}
        for group in self.groups:
            rep = self.model.repellers[group.members[0]]
            out[group.members] = (exact_interval(exact(rep.center[0])),
                                  exact_interval(exact(rep.center[1])),
                                  exact_interval(rep.exact_offset))
        return out

    def _exact_group(self, group: RepellerGroup):
        return self._exact_groups[group.members]

    def rho_range(self, group: RepellerGroup, bounds) -> codac.Interval:
        """Enclosure of rho (centre distance minus offset) over the box."""
        X = self.box(bounds)
        cx, cy, off = self._exact_group(group)
        return codac.sqrt(codac.sqr(X[0] - cx) + codac.sqr(X[1] - cy)) - off

    def radial_bound(self, k: int, bounds, goal) -> float:
        """Upper bound of ``e_r . grad U`` over the box minus the pole of group ``k``.

        ``e_r`` is the unit vector away from group ``k``'s centre. The group's own terms
        contribute at most ``sum phi'(rho_max)`` (phi' increasing, negative inside rho0); every
        other term at most its gradient norm; attraction at most ``k_att max |q - goal|``.
        A negative bound proves grad U != 0 on the part of the box that is in the domain,
        however close the box comes to the pole.
        """
        group = self.groups[k]
        total = 0.0
        rho = self.rho_range(group, bounds)
        for i in group.members:
            total += self._dphi_range(self.model.repellers[i].rho0, rho)[1]
        for j, other in enumerate(self.groups):
            if j == k:
                continue
            rho_j = self.rho_range(other, bounds)
            for i in other.members:
                lo, _ = self._dphi_range(self.model.repellers[i].rho0, rho_j)
                total += -lo
        X = self.box(bounds)
        dist = codac.sqrt(codac.sqr(X[0] - codac.Interval(goal[0]))
                          + codac.sqr(X[1] - codac.Interval(goal[1])))
        total += self.k_att * dist.ub()
        # Floating sums of upper bounds: widen by a relative ulp-scale margin.
        return total + 1e-12 * abs(total) if math.isfinite(total) else total

    def _groups_in_reach(self, X, bounds) -> list:
        """``(n, dx, dy, dist, rho)`` for every group whose influence may reach the box.

        A group is skipped when a cheap float test (with a wide margin for rounding) or the
        interval lower bound of its rho shows it is beyond every member's rho0, where its
        terms are exactly 0 on the box.
        """
        (xlo, xhi), (ylo, yhi) = bounds
        exact_groups = self._exact_groups
        out = []
        for n, group in enumerate(self.groups):
            gx_, gy_ = group.center
            near_x = max(xlo - gx_, 0.0, gx_ - xhi)
            near_y = max(ylo - gy_, 0.0, gy_ - yhi)
            if math.hypot(near_x, near_y) - group.offset > max(group.rho0) * (1 + 1e-9) + 1e-12:
                continue
            cx, cy, off = exact_groups[group.members]
            dx, dy = X[0] - cx, X[1] - cy
            dist = codac.sqrt(codac.sqr(dx) + codac.sqr(dy))
            rho = dist - off
            if rho.lb() >= max(group.rho0):
                continue
            out.append((n, dx, dy, dist, rho))
        return out

    def polar_terms(self, bounds, goal):
        """Per-term pieces of grad U over the box in polar form.

        Returns ``(ax, ay, terms)``: the attraction ``k_att (q - goal)`` as two Intervals, and
        for every group within reach of the box ``(phi', ex, ey)``, the range of the summed
        phi' of its members over the box and the enclosure of its unit vector ``e_r``.
        Each term's gradient is ``phi'(rho) e_r`` (chain rule on eq. (2)); the range of phi' is
        taken over ``rho`` *clipped to (0, rho0]*, so a box that straddles a switching circle
        gets the true hull of both branches instead of the inner formula continued outside.
        """
        # Two Intervals, not an IntervalVector: building one costs more than this whole
        # attraction term, and only its components are used.
        X = (codac.Interval(*bounds[0]), codac.Interval(*bounds[1]))
        k = codac.Interval(self.k_att)
        ax = k * (X[0] - codac.Interval(goal[0]))
        ay = k * (X[1] - codac.Interval(goal[1]))
        terms = []
        unit = codac.Interval(-1.0, 1.0)
        for n, dx, dy, dist, rho in self._groups_in_reach(X, bounds):
            dphi, _ = self._group_ranges(n, rho)
            if dist.lb() > 0:
                ex, ey = (dx / dist) & unit, (dy / dist) & unit
            else:
                ex = ey = unit
            terms.append((dphi, ex, ey))
        return ax, ay, terms

    def polar_gradient(self, bounds, goal, *, terms=None
                       ) -> tuple[codac.Interval, codac.Interval]:
        """Enclosure of grad U from :meth:`polar_terms` (tight across switching circles)."""
        ax, ay, terms = self.polar_terms(bounds, goal) if terms is None else terms
        for dphi, ex, ey in terms:
            ax = ax + dphi * ex
            ay = ay + dphi * ey
        return ax, ay

    def polar_directional(self, bounds, goal, d, *, terms=None) -> codac.Interval:
        """Enclosure of ``d . grad U`` from :meth:`polar_terms`."""
        ax, ay, terms = self.polar_terms(bounds, goal) if terms is None else terms
        d0, d1 = codac.Interval(float(d[0])), codac.Interval(float(d[1]))
        total = d0 * ax + d1 * ay
        for dphi, ex, ey in terms:
            total = total + dphi * (d0 * ex + d1 * ey)
        return total

    def polar_hessian(self, bounds, goal) -> list[list[codac.Interval]]:
        """Enclosure of the (generalised) Hessian from the polar form of each term.

        A term ``phi(rho)`` with ``rho = |q - c| - offset`` has Hessian
        ``phi'' e e^T + (phi' / |q - c|) (I - e e^T)``; phi'' and phi' are enclosed over the
        box's rho range (the hull with the outer branch 0 across a switching circle). This is
        much tighter than the Cartesian natural extension near repellers.
        """
        X = (codac.Interval(*bounds[0]), codac.Interval(*bounds[1]))
        k = codac.Interval(self.k_att)
        hxx, hxy, hyy = k, codac.Interval(0.0), k
        unit = codac.Interval(-1.0, 1.0)
        for n, dx, dy, dist, rho in self._groups_in_reach(X, bounds):
            if dist.lb() <= 0:
                inf = codac.Interval(-_INF, _INF)
                return [[inf, inf], [inf, inf]]
            dphi, d2 = self._group_ranges(n, rho, second=True)
            d1 = dphi / dist
            ex, ey = (dx / dist) & unit, (dy / dist) & unit
            exx, eyy = codac.sqr(ex), codac.sqr(ey)
            exy = ex * ey
            hxx = hxx + d2 * exx + d1 * (codac.Interval(1.0) - exx)
            hyy = hyy + d2 * eyy + d1 * (codac.Interval(1.0) - eyy)
            hxy = hxy + (d2 - d1) * exy
        return [[hxx, hxy], [hxy, hyy]]

    @cached_property
    def _float_dphi(self) -> dict:
        # phi' as a plain float function per influence radius, for :meth:`direction_hint`.
        p = radial_profile()
        return {r.rho0: sp.lambdify(p.rho, p.dphi.subs({p.k_rep: self.model.k_rep,
                                                        p.rho0: exact(r.rho0)}), "math")
                for r in self.model.repellers}

    def direction_hint(self, q, goal) -> tuple[float, float]:
        """Float grad U at one point from the polar form, with no interval work.

        Only for choosing test directions: nothing is proved from it, so its rounding does
        not matter. Returns non-finite values at a pole.
        """
        x, y = float(q[0]), float(q[1])
        vx, vy = self.k_att * (x - goal[0]), self.k_att * (y - goal[1])
        dphi = self._float_dphi
        for group in self.groups:
            ex, ey = x - group.center[0], y - group.center[1]
            dist = math.hypot(ex, ey)
            rho = dist - group.offset
            if rho >= max(group.rho0):
                continue
            if rho <= 0 or dist == 0:
                return math.nan, math.nan
            s = sum(dphi[r0](rho) for r0 in group.rho0 if rho <= r0)
            vx += s * ex / dist
            vy += s * ey / dist
        return vx, vy

    def point_gradient(self, q, goal) -> np.ndarray:
        """Float grad U at one point (numpy back end), for choosing test directions."""
        return self.model.numpy.gradient(np.asarray(q, dtype=float), np.asarray(goal, float))


def c1_expression_proved(expr: sp.Expr, variables=("rho", "d_goal")) -> bool:
    """Whether a user repulsion ``expr`` is proved C^1 in ``rho`` and ``d_goal``.

    Krawczyk's test needs grad U continuous. Each ``Piecewise`` branch switch must be one
    equation solved uniquely for ``rho`` or ``d_goal``, where the two sides agree in value and in
    both partial derivatives. ``abs``, ``min`` and ``max`` are not proved as such: pass the
    formula's :func:`apfcheck.expr.piecewise_form`, whose switches are checked like the rest.

    Examples
    --------
    >>> from apfcheck.potential.families import expression_symbols
    >>> v = expression_symbols()
    >>> rho, rho0 = v["rho"], v["rho0"]
    >>> c1_expression_proved(sp.Piecewise(((1/rho - 1/rho0)**2, rho <= rho0), (0, True)))
    True
    >>> c1_expression_proved(sp.Piecewise((1/rho - 1/rho0, rho <= rho0), (0, True)))
    False
    """
    if expr.atoms(sp.Abs, sp.Min, sp.Max):
        return False
    syms = {str(s): s for s in expr.free_symbols}
    wrt = [syms[v] for v in variables if v in syms]
    for pw in expr.atoms(sp.Piecewise):
        for k in range(len(pw.args) - 1):
            value, cond = pw.args[k]
            rest = pw.args[k + 1:]
            other = sp.Piecewise(*rest) if len(rest) > 1 else rest[0][0]
            if not isinstance(cond, sp.core.relational.Relational):
                return False
            level = cond.lhs - cond.rhs
            unknown = [s for s in wrt if s in level.free_symbols]
            if len(unknown) != 1:
                return False
            try:
                sol = sp.solve(sp.Eq(level, 0), unknown[0])
            except (NotImplementedError, ValueError, TypeError):
                return False
            if len(sol) != 1:
                return False
            gap = value - other
            for e in (gap, *(sp.diff(gap, v) for v in wrt)):
                if sp.simplify(e.subs(unknown[0], sol[0])) != 0:
                    return False
    return True


@interval_class
@dataclass(frozen=True, eq=False)
class CartesianIntervalModel(IntervalModel):
    """codac enclosures of grad U and its Hessian for any potential family.

    The polar forms of :class:`IntervalModel` rest on the radial structure of eq. (2) with
    quadratic attraction; every other family (:mod:`apfcheck.potential.families`) is enclosed
    by codac's natural extension of the SymPy gradient and Hessian themselves. It proves no
    pole-free discs (no radial bound), so a family with poles leaves their neighbourhoods
    undecided and the enumeration incomplete, which it says. ``bodies`` are discs outside the
    domain (obstacles of a navigation function, bodies in surface mode).

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> from dataclasses import replace
    >>> s = load_scenario("paper")
    >>> s = replace(s, potential=replace(s.potential, attractive="conic"))
    >>> im = CartesianIntervalModel.from_scenario(s)
    >>> g = im.gradient(((0.6, 0.7), (0.6, 0.7)), (0.0, 0.0))
    >>> g[0].lb() > 0 and g[1].lb() > 0
    True
    """

    @classmethod
    def from_scenario(cls, scenario, *, parked: Sequence[Sequence[float]] = ()
                      ) -> CartesianIntervalModel:
        """Build the enclosures for ``scenario``'s potential (any family)."""
        model = PotentialModel.from_scenario(scenario, parked=parked)
        return cls(model, float(model.k_att))

    @cached_property
    def groups(self) -> tuple[RepellerGroup, ...]:
        """None: this model uses no per-repeller radial structure."""
        return ()

    @cached_property
    def bodies(self) -> tuple[tuple[tuple[float, float], float], ...]:
        """Discs ``(centre, radius)`` that are not part of the domain."""
        fam = self.model.family
        if fam.replaces_sum:
            return tuple(((float(c[0]), float(c[1])), float(r)) for c, r in fam.obstacles)
        return tuple((tuple(r.center), r.offset) for r in self.model.repellers if r.offset > 0)

    @cached_property
    def c1_proved(self) -> bool:
        """Whether grad U is proved continuous across every switching set (every built-in
        family is C^1 on its domain by construction; a user expression is checked)."""
        fam = self.model.family
        if fam.repulsive != "expression":
            return True
        return c1_expression_proved(fam.parsed_expression.lowered)

    @cached_property
    def _gradient_exprs(self) -> list[sp.Expr]:
        # A navigation function's obstacles bound its domain: enclose grad U over the part of
        # a box in the free space (sphere factors clipped at 0), not the formula inside them.
        fam = self.model.family
        if fam.replaces_sum:
            from apfcheck.potential.families import navigation_gradient_clipped

            return navigation_gradient_clipped(fam, *self.model.symbols)
        return list(self.model.gradient)

    @cached_property
    def _smooth_functions(self):
        # The navigation function is analytic on the free space, so on a box clear of every
        # sphere codac's centred form (intersected with the natural one) is sound, and much
        # tighter where the function is flat.
        x, g, d = self._vars
        cache: dict = {}
        gx, gy = (sympy_to_codac(e, self._mapping, cache) for e in self.model.gradient)
        return (codac.AnalyticFunction([x, g], codac.vec(gx, gy)),
                codac.AnalyticFunction([x, g, d], d[0] * gx + d[1] * gy))

    def _clear_of_spheres(self, bounds) -> bool:
        fam = self.model.family
        if not fam.replaces_sum:
            return False
        (xlo, xhi), (ylo, yhi) = bounds
        for c, r in self.bodies:
            near = math.hypot(max(xlo - c[0], 0.0, c[0] - xhi), max(ylo - c[1], 0.0, c[1] - yhi))
            if near <= r * (1 + 1e-6):
                return False
        (c0x, c0y), r0sq = fam.world
        far = math.hypot(max(abs(xlo - float(c0x)), abs(xhi - float(c0x))),
                         max(abs(ylo - float(c0y)), abs(yhi - float(c0y))))
        return far < math.sqrt(float(r0sq)) * (1 - 1e-6)

    def gradient(self, bounds, goal) -> codac.IntervalVector:
        if self._clear_of_spheres(bounds):
            return self._smooth_functions[0].eval(codac.EvalMode.DEFAULT, self.box(bounds),
                                                  self.point(goal))
        return super().gradient(bounds, goal)

    def directional(self, bounds, goal, d) -> codac.Interval:
        if self._clear_of_spheres(bounds):
            return self._smooth_functions[1].eval(codac.EvalMode.DEFAULT, self.box(bounds),
                                                  self.point(goal), self.point(d))
        return super().directional(bounds, goal, d)

    def polar_terms(self, bounds, goal):
        g = self.gradient(bounds, goal)
        return g[0], g[1], []

    def polar_directional(self, bounds, goal, d, *, terms=None) -> codac.Interval:
        return self.directional(bounds, goal, d)

    def polar_hessian(self, bounds, goal) -> list[list[codac.Interval]]:
        h = self.hessian_function.eval(_NATURAL, self.box(bounds), self.point(goal))
        return [[h[0], h[1]], [h[2], h[3]]]

    def hessian(self, bounds, goal) -> list[list[codac.Interval]]:
        return self.polar_hessian(bounds, goal)

    def near_gradient(self, bounds, goal):
        g = self.gradient(bounds, goal)
        return g[0], g[1]

    def radial_bound(self, k: int, bounds, goal) -> float:
        return _INF

    def direction_hint(self, q, goal) -> tuple[float, float]:
        with np.errstate(all="ignore"):
            g = self.point_gradient(q, goal)
        return float(g[0]), float(g[1])


def uses_radial_model(scenario) -> bool:
    """Whether the Khatib-specific :class:`IntervalModel` applies (quadratic + Khatib)."""
    pot = scenario.potential
    return pot.attractive == "quadratic" and pot.repulsive == "khatib"


def interval_model_for(scenario, *, parked: Sequence[Sequence[float]] = ()) -> IntervalModel:
    """The sharpest interval model that is sound for ``scenario``'s potential family."""
    cls = IntervalModel if uses_radial_model(scenario) else CartesianIntervalModel
    return cls.from_scenario(scenario, parked=parked)
