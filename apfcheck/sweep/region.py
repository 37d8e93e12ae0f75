"""Certified parameter regions: where one robot's potential has no false minimum, for every
parameter value in a box.

For a box ``P`` of potential parameters (one or two of ``k_rep``, ``rho0``, ``k_att`` for the
additive families, ``kappa`` for the navigation function, each an interval) and one goal, a
branch-and-prune over the arena proves that every critical point of U outside the goal's ball
is a saddle, *for every parameter in P*: each arena box is discarded when the interval
enclosure of grad U over (box x P) excludes 0, or when the Hessian determinant is negative over
it (any zero there is a saddle, not a minimum). Poles get a zero-free disc, proved by a radial
bound (below).

The enclosures are the scenario's own potential, whatever its family: they are compiled from
:attr:`~apfcheck.potential.PotentialModel.parametric` (gains, centres and radii as symbols) by
the same SymPy -> codac translator as the fixed-parameter enumeration
(:func:`apfcheck.equilibria.intervals.compile_function`), with the swept parameters as one more
interval input and every other symbol bound to the scenario's exact value. Nothing here
restates a formula. One codac function per repeller group (same centre and offset), so a box
pays only for the groups that reach it; for families whose terms vanish beyond ``rho0`` by
construction (``khatib``, ``ge-cui``) a swept ``rho0`` is cut to ``rho0 >= rho`` on each group
(the pairs below it give the outer branch, 0), so the enclosure tightens as boxes shrink.

The navigation function (``parametric`` is None) varies ``kappa``: its critical points and
their types are those of the scale-free map ``F = kappa beta grad(gamma) - gamma grad(beta)``
(:mod:`apfcheck.equilibria.scale_free` proves it for every real ``kappa >= 1``), built by
:func:`~apfcheck.potential.families.navigation_scale_free_map` with ``kappa`` a symbol and
compiled the same way; obstacle discs are outside the domain.

Pole rule, valid for every additive family. Near a repeller centre ``c`` (centre distance,
offset 0) the co-centred terms have radial component ``e_r . grad = sum dP/drho +
(e_r . e_g) dP/dd`` of the family's profile ``P(rho, d_goal)``
(:attr:`~apfcheck.potential.PotentialModel.repulsive_profile`). ``R_m = rho^m`` times that,
expanded by SymPy with the smallest ``m`` that leaves no negative power of rho, is enclosed
over ``rho in [0, R]``, the square's goal distances, ``e_r . e_g in [-1, 1]`` and P. If its
upper bound ``s`` is negative, then for ``0 < rho <= R`` the radial component is at most
``s / R^m`` (divide by ``rho^m <= R^m``): a pull that, when it beats the rest of grad U
(bounded over the square), proves the disc zero-free. A family whose profile admits no such
``m`` (or whose bound is not negative) gets no disc, and every parameter box stays unproved
there; a pole in ``distance = "surface"`` mode (a circle) is not handled and is never proved.

A parameter box that cannot be proved is split (both axes) down to ``depth``; a box still
unproved at the limit is *refuted* when :func:`~apfcheck.equilibria.find_critical_points` (the
independent certified enumeration, with its mpmath re-validation) finds a certified false
minimum at the box centre (``kappa``: the nearest integer in the box), and *undecided*
otherwise. The result is a paving of the parameter plane into proved, refuted and undecided
boxes.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import sympy as sp

from apfcheck.equilibria._codac import codac, interval_class, with_interval_rounding
from apfcheck.equilibria.intervals import compile_function, exact_interval
from apfcheck.errors import InvalidArgument
from apfcheck.sweep.schema import PAVING_STATUSES, PavingStatus

__all__ = ["REGION_PARAMS", "Paving", "PavingBox", "certify_box", "pave", "region_model"]

#: Potential parameters a region may vary (scenario keys ``potential.<name>``): the gains and
#: radius of the additive families, ``kappa`` of the navigation function.
REGION_PARAMS = ("k_rep", "rho0", "k_att", "kappa")

_I = codac.Interval
_NATURAL = codac.EvalMode.NATURAL


@dataclass(frozen=True)
class PavingBox:
    """One parameter box and its status ``proved``, ``refuted`` or ``undecided``.

    ``bounds`` maps each parameter to ``(lo, hi)``; ``detail`` says what decided it (for a
    refuted box, the certified false minimum found at ``witness_params``).
    """

    bounds: Mapping[str, tuple[float, float]]
    status: PavingStatus
    depth: int
    detail: str = ""
    witness_params: Mapping[str, float] | None = None
    witness: Mapping[str, Any] | None = None

    def to_json_dict(self) -> dict[str, Any]:
        return {"bounds": {k: list(v) for k, v in self.bounds.items()}, "status": str(self.status),
                "depth": self.depth, "detail": self.detail,
                "witness_params": dict(self.witness_params) if self.witness_params else None,
                "witness": dict(self.witness) if self.witness else None}


@dataclass(frozen=True)
class Paving:
    """A paving of a parameter box for one scenario and its goals."""

    scenario: str
    goals: tuple[str, ...]
    params: tuple[str, ...]
    domain: Mapping[str, tuple[float, float]]
    depth: int
    boxes: tuple[PavingBox, ...]
    property: str = "no critical point other than saddles outside the goal's ball"
    base: Mapping[str, float] = field(default_factory=dict)
    stats: Mapping[str, Any] = field(default_factory=dict)

    def area_fraction(self, status: str) -> float:
        """Fraction of the domain's volume covered by boxes of ``status``."""
        full = math.prod(hi - lo for lo, hi in self.domain.values())
        part = sum(math.prod(hi - lo for lo, hi in b.bounds.values())
                   for b in self.boxes if b.status == status)
        return part / full if full > 0 else 0.0

    def to_json_dict(self) -> dict[str, Any]:
        return {"kind": "apfcheck.paving", "scenario": self.scenario, "goals": list(self.goals),
                "params": list(self.params),
                "domain": {k: list(v) for k, v in self.domain.items()}, "depth": self.depth,
                "property": self.property, "base": dict(self.base),
                "fractions": {s: round(self.area_fraction(s), 6)
                              for s in PAVING_STATUSES},
                "boxes": [b.to_json_dict() for b in self.boxes], "stats": dict(self.stats)}


#: Repulsions whose term is 0 for rho > rho0 by construction
#: (:func:`apfcheck.potential.families.repulsive_family_term`).
_CUTOFF = ("khatib", "ge-cui")
#: Largest power of rho tried by the pole rule.
_MAX_POLE_ORDER = 8


def _dist_range(X: _I, Y: _I, c) -> tuple[float, float]:
    """Outward-rounded (min, max) distance from the box to the point ``c``."""
    dx = max(X.lb() - c[0], 0.0, c[0] - X.ub())
    dy = max(Y.lb() - c[1], 0.0, c[1] - Y.ub())
    fx = max(abs(X.lb() - c[0]), abs(X.ub() - c[0]))
    fy = max(abs(Y.lb() - c[1]), abs(Y.ub() - c[1]))
    lo = codac.sqrt(codac.sqr(_I(dx)) + codac.sqr(_I(dy)))
    hi = codac.sqrt(codac.sqr(_I(fx)) + codac.sqr(_I(fy)))
    return lo.lb(), hi.ub()


_enclose = with_interval_rounding(exact_interval)


def _box(X: _I, Y: _I) -> codac.IntervalVector:
    return codac.IntervalVector([[X.lb(), X.ub()], [Y.lb(), Y.ub()]])


def _zeros(n: int) -> codac.IntervalVector:
    return codac.IntervalVector([_I(0.0)] * n)


def _point(p) -> codac.IntervalVector:
    return codac.IntervalVector([[float(p[0]), float(p[0])], [float(p[1]), float(p[1])]])


def _factor(expr: sp.Expr) -> sp.Expr:
    try:
        return sp.factor(expr)
    except (sp.PolynomialError, NotImplementedError, ValueError, TypeError):
        return expr


def _negative_power(expr: sp.Expr, rho: sp.Symbol) -> bool:
    """Whether ``expr`` divides by something that vanishes at rho = 0 (a pole left)."""
    return any(a.exp.is_negative and rho in a.base.free_symbols and a.base.subs(rho, 0) == 0
               for a in expr.atoms(sp.Pow))


@dataclass(frozen=True)
class _Group:
    """Co-centred repeller terms compiled together (one codac function each).

    ``swept`` is set when every member's rho0 is the swept ``rho0``; ``fixed_rho0`` holds the
    members' fixed radii otherwise.
    """

    center: tuple[float, float]
    offset: float
    swept: bool
    fixed_rho0: tuple[float, ...]
    gradient: Any
    hessian: Any
    #: ``(count, rho0, f)`` per distinct member radius (``rho0`` None: the swept one), ``f``
    #: the profile's derivatives ``(P_r, P_d, P_rr, P_rd, P_dd)`` at (rho, d_goal; params).
    polar: tuple = ()


@interval_class
class _AdditiveModel:
    """Interval grad U and Hessian over (arena box x parameter box) of an additive family,
    compiled from the scenario's :attr:`~apfcheck.potential.PotentialModel.parametric`."""

    def __init__(self, scenario, names: tuple[str, ...]):
        from apfcheck.potential import PotentialModel, exact

        pot = scenario.potential
        model = PotentialModel.from_scenario(scenario)
        template, syms, vals = model.parametric
        x, y, gx, gy = model.symbols
        self.names = names
        self.family = model.family
        self.cutoff = model.family.repulsive in _CUTOFF
        by_name = {s.name: s for s in syms}
        sweepable = {"k_att": [by_name["_k_att"]], "k_rep": [by_name["_k_rep"]],
                     # Trees and parked robots use potential.rho0; fires their own fire_rho0.
                     "rho0": [by_name[f"_rho0_{i}"] for i, r in enumerate(model.repellers)
                              if r.kind != "fire"]}
        present = template.free_symbols
        pvars = sp.symbols(" ".join(f"_p_{n}" for n in names), real=True, seq=True)
        bind: dict[sp.Symbol, sp.Expr] = dict(zip(syms, vals, strict=True))
        for n, pv in zip(names, pvars, strict=True):
            if n not in sweepable:
                raise InvalidArgument(f"param {n}: potential.repulsive = {pot.repulsive!r} has "
                                      f"no {n} (only the navigation function does)")
            used = [s for s in sweepable[n] if s in present]
            if not used:
                raise InvalidArgument(
                    f"param {n}: the potential of scenario {scenario.name!r} does not depend on "
                    f"potential.{n} (attractive = {pot.attractive!r}, repulsive = "
                    f"{pot.repulsive!r}, {len(sweepable['rho0'])} repellers use rho0)")
            bind.update({s: pv for s in used})
        self._rho0_index = names.index("rho0") if "rho0" in names else None
        # Which repeller owns each term of the template (a term names only its own centre).
        owner_of = {}
        for s in syms:
            m = re.fullmatch(r"_(?:cx|cy|rho0_|off)(\d+)", s.name)
            if m:
                owner_of[s] = int(m.group(1))
        own: dict[int | None, list[sp.Expr]] = {}
        for arg in (template.args if isinstance(template, sp.Add) else (template,)):
            owners = {owner_of[s] for s in arg.free_symbols if s in owner_of}
            key = owners.pop() if len(owners) == 1 else None
            if owners:  # a term of two repellers: never built, but keep it sound
                key = None
            own.setdefault(key, []).append(arg)
        inputs = [(x, y), (gx, gy), tuple(pvars)]

        def compiled(expr: sp.Expr):
            expr = expr.xreplace(bind)
            grad = [sp.diff(expr, v) for v in (x, y)]
            hess = [sp.diff(expr, x, x), sp.diff(expr, x, y), sp.diff(expr, y, y)]
            try:
                return compile_function(grad, inputs), compile_function(hess, inputs)
            except InvalidArgument as e:
                raise InvalidArgument(f"potential.repulsive = {pot.repulsive!r}: cannot enclose "
                                      f"the potential in interval arithmetic ({e})") from None

        self._attraction = compiled(sp.Add(*own.get(None, ())))
        swept_r0 = {s for s in sweepable["rho0"] if bind.get(s) in pvars}
        found: dict[tuple, list[int]] = {}
        for i, r in enumerate(model.repellers):
            swept = by_name[f"_rho0_{i}"] in swept_r0
            found.setdefault((tuple(map(float, r.center)), r.offset, swept), []).append(i)
        profile, (rho, d, kr, r0) = model.repulsive_profile
        inner = profile
        if self.cutoff:
            # Piecewise((inner, rho <= rho0), (0, True)) by construction of the family.
            (inner, _), (zero, last) = profile.args
            if zero != 0 or last is not sp.true:
                raise AssertionError(f"unexpected {pot.repulsive} profile {profile}")
        derivs = [sp.diff(inner, rho), sp.diff(inner, d), sp.diff(inner, rho, rho),
                  sp.diff(inner, rho, d), sp.diff(inner, d, d)]
        k_rep = bind[by_name["_k_rep"]]
        polar_fns: dict = {}

        u = sp.Symbol("_u", positive=True)

        def polar_of(r0_value):
            if r0_value not in polar_fns:
                exprs = [e.xreplace({kr: k_rep, r0: r0_value}) for e in derivs]
                f = compile_function(exprs, [(rho, d), tuple(pvars)])
                scaled = None
                if self.cutoff and r0_value in pvars:
                    # rho = u rho0 with u in (0, 1] covers exactly the pairs where the inner
                    # branch applies; over a wide swept rho0 it keeps the signs the (rho,
                    # rho0) box loses (e.g. phi' <= 0 inside), and the two are intersected.
                    # Factored, so that a factor such as (1 - u) keeps its sign.
                    scaled = compile_function([_factor(e.xreplace({rho: u * r0_value}))
                                               for e in exprs], [(u, d), tuple(pvars)])
                polar_fns[r0_value] = (f, scaled)
            return polar_fns[r0_value]

        groups = []
        for (center, offset, swept), members in found.items():
            g, h = compiled(sp.Add(*(a for i in members for a in own.get(i, ()))))
            radii: dict = {}
            for i in members:
                r0_i = bind[by_name[f"_rho0_{i}"]]
                radii[r0_i] = radii.get(r0_i, 0) + 1
            polar = tuple((count, None if r0_i in pvars else _enclose(r0_i), polar_of(r0_i))
                          for r0_i, count in radii.items())
            groups.append(_Group(center, offset, swept,
                                 tuple(float(model.repellers[i].rho0) for i in members),
                                 g, h, polar))
        self.groups = tuple(groups)
        self._uses_d = d in set().union(*(e.free_symbols for e in derivs))
        self._centres = {grp.center: (_enclose(exact(grp.center[0])),
                                      _enclose(exact(grp.center[1]))) for grp in groups}
        # The pole rule's radial component per pole (centre, offset): sum over its members.
        c = sp.Symbol("_c", real=True)
        radial_of = sp.diff(profile, rho) + c * sp.diff(profile, d)
        self._poles: dict[tuple, tuple] = {}
        k_rep = bind[by_name["_k_rep"]]
        for i, r in enumerate(model.repellers):
            key = (tuple(map(float, r.center)), r.offset)
            r0_i = bind[by_name[f"_rho0_{i}"]]
            term = radial_of.xreplace({kr: k_rep, r0: r0_i})
            self._poles.setdefault(key, [])
            self._poles[key].append(term)
        self._pole_functions = {key: self._pole_function(sp.Add(*terms), rho, d, c, pvars)
                                for key, terms in self._poles.items()}

    @staticmethod
    def _pole_function(radial: sp.Expr, rho, d, c, pvars):
        """``(m, f)``: the smallest m with ``rho^m radial`` free of negative powers of rho,
        and that product compiled with inputs (rho, d_goal, c, params); None when no m up
        to :data:`_MAX_POLE_ORDER` works (no pole rule for this profile)."""
        for m in range(_MAX_POLE_ORDER + 1):
            expr = sp.expand(sp.piecewise_fold(rho**m * radial))
            if _negative_power(expr, rho):
                continue
            try:
                return m, compile_function([expr], [(rho, d, c), tuple(pvars)])
            except InvalidArgument:
                return None
        return None

    def param_box(self, params: Mapping[str, tuple[float, float]]) -> codac.IntervalVector:
        return codac.IntervalVector([list(params[n]) for n in self.names])

    def _reach(self, group: _Group, X: _I, Y: _I, P) -> tuple[float, float] | None:
        """The group's (rho_lo, rho_hi) over the box, None when its terms are 0 there."""
        near, far = _dist_range(X, Y, group.center)
        off = _I(group.offset)
        rho_lo, rho_hi = (_I(near) - off).lb(), (_I(far) - off).ub()
        if self.cutoff:
            reach = max(group.fixed_rho0) * (1 + 1e-9) + 1e-12
            if group.swept:
                reach = P[self._rho0_index].ub() * (1 + 1e-9) + 1e-12
            if rho_lo > reach:
                return None
        return rho_lo, rho_hi

    def _group_params(self, group: _Group, rho_lo: float, P):
        # A swept rho0 below the box's least rho switches every member to its outer branch,
        # 0: evaluate on rho0 >= rho_lo and add 0 to the hull (families in _CUTOFF only).
        if not (self.cutoff and group.swept):
            return P, False
        k = self._rho0_index
        if rho_lo <= P[k].lb():
            return P, False
        Q = codac.IntervalVector(P)
        Q[k] = _I(rho_lo, P[k].ub())
        return Q, True

    def _polar(self, group: _Group, X: _I, Y: _I, goal, P, reach, *, hessian: bool):
        """The group's gradient ``(gx, gy)`` or Hessian ``(hxx, hxy, hyy)`` over (box x P) by
        the chain rule on its profile: ``grad = P_r e_r + P_d e_g`` and
        ``Hess = P_rr e_r e_r^T + P_r / |q - c| (I - e_r e_r^T) + P_rd (e_r e_g^T + e_g e_r^T)
        + P_dd e_g e_g^T + P_d / d (I - e_g e_g^T)``, with rho as one interval (no dependency
        between the box's coordinates) and, for a family with a cut-off, the inner branch
        evaluated only where it applies (rho <= rho0) and 0 added where the outer one may.
        None when the box meets the goal and the profile depends on d_goal."""
        unit = _I(-1.0, 1.0)
        cx, cy = self._centres[group.center]
        dx, dy = X - cx, Y - cy
        dist = codac.sqrt(codac.sqr(dx) + codac.sqr(dy))
        ex, ey = (dx / dist) & unit, (dy / dist) & unit
        gx, gy = X - _I(goal[0]), Y - _I(goal[1])
        dg = codac.sqrt(codac.sqr(gx) + codac.sqr(gy))
        if self._uses_d and dg.lb() <= 0:
            return None
        ux, uy = ((gx / dg) & unit, (gy / dg) & unit) if self._uses_d else (unit, unit)
        D = [dg.lb(), dg.ub()] if self._uses_d else [1.0, 1.0]
        a, b = reach
        k = self._rho0_index
        tot = None
        for count, r0c, (f, scaled) in group.polar:
            r0 = P[k] if r0c is None else r0c
            Q, hull0, lo, hi = P, False, a, b
            if self.cutoff:
                if a > r0.ub():
                    continue
                hi = min(b, r0.ub())
                hull0 = b >= r0.lb()
                if r0c is None and a > r0.lb():
                    Q = codac.IntervalVector(P)
                    Q[k] = _I(a, r0.ub())
            v = f.eval(_NATURAL, codac.IntervalVector([[lo, hi], D]), Q)
            if scaled is not None:
                r0q = Q[k]
                ulo = (_I(lo) / _I(r0q.ub())).lb()
                uhi = min(1.0, (_I(hi) / _I(r0q.lb())).ub())
                if ulo <= uhi:
                    w = scaled.eval(_NATURAL, codac.IntervalVector([[ulo, uhi], D]), Q)
                    both = v & w
                    v = v if both.is_empty() else both
            if hull0:
                v = v | codac.IntervalVector([_I(0.0)] * 5)
            v = v * float(count) if count > 1 else v
            tot = v if tot is None else tot + v
        if tot is None:
            return _zeros(3 if hessian else 2)
        pr, pd, prr, prd, pdd = (tot[i] for i in range(5))
        if not hessian:
            out = [pr * ex, pr * ey]
            if self._uses_d:
                out = [out[0] + pd * ux, out[1] + pd * uy]
            return codac.IntervalVector(out)
        t = pr / dist
        exx, eyy = codac.sqr(ex), codac.sqr(ey)
        s_ = prr - t
        h = [t + s_ * exx, s_ * (ex * ey), t + s_ * eyy]
        if self._uses_d:
            u = pd / dg
            w = pdd - u
            h = [h[0] + u + w * codac.sqr(ux) + 2.0 * prd * (ex * ux),
                 h[1] + w * (ux * uy) + prd * (ex * uy + ey * ux),
                 h[2] + u + w * codac.sqr(uy) + 2.0 * prd * (ey * uy)]
        return codac.IntervalVector(h)

    def _terms(self, X: _I, Y: _I, goal, P, *, hessian: bool, skip=None):
        """Sum of the attraction and every group in reach, as ``(gx, gy)`` or
        ``(hxx, hxy, hyy)``: the intersection of the Cartesian enclosure (the template's own
        derivatives) and the polar one (:meth:`_polar`), both sound. None when a pole meets
        the box."""
        q = _box(X, Y)
        G = _point(goal)
        which = 1 if hessian else 0
        cart = self._attraction[which].eval(_NATURAL, q, G, P)
        polar = codac.IntervalVector(cart)
        for group in self.groups:
            if skip is not None and (group.center, group.offset) == skip:
                continue
            reach = self._reach(group, X, Y, P)
            if reach is None:
                continue
            if reach[0] <= 0:
                return None
            Q, hull0 = self._group_params(group, reach[0], P)
            v = (group.hessian if hessian else group.gradient).eval(_NATURAL, q, G, Q)
            if hull0:
                v = v | _zeros(v.size())
            cart = cart + v
            if polar is not None:
                pv = self._polar(group, X, Y, goal, P, reach, hessian=hessian)
                polar = None if pv is None else polar + pv
        if polar is None:
            return cart
        both = cart & polar
        # Both contain the true range, so they meet; guard anyway: never an empty enclosure.
        return cart if both.is_empty() else both

    def gradient(self, X: _I, Y: _I, goal, P) -> tuple[_I, _I] | None:
        """Enclosure of grad U over (box x P); None when a pole lies in the box."""
        v = self._terms(X, Y, goal, P, hessian=False)
        return None if v is None else (v[0], v[1])

    def hessian_det(self, X: _I, Y: _I, goal, P) -> _I | None:
        """Enclosure of det Hess U over (box x P), the hull of both branches on a switching
        circle; None when a pole lies in the box."""
        v = self._terms(X, Y, goal, P, hessian=True)
        return None if v is None else v[0] * v[2] - codac.sqr(v[1])

    def poles(self) -> tuple[tuple[tuple[float, float], float], ...]:
        """``(centre, offset)`` of every repeller pole."""
        return tuple(self._poles)

    def hole(self, pole, goal, P) -> tuple[float | None, str]:
        """Radius of a disc around ``pole`` proved free of critical points for every
        parameter in P (None when not proved), and why."""
        center, offset = pole
        if offset > 0:
            return None, "surface distance: the pole is a circle, not handled here"
        rule = self._pole_functions[pole]
        if rule is None:
            return None, (f"no pole rule for repulsive = {self.family.repulsive!r} (no power "
                          f"of rho up to {_MAX_POLE_ORDER} bounds its radial pull)")
        m, f = rule
        eps = 0.05
        for _ in range(8):
            X = _I(center[0] - eps, center[0] + eps)
            Y = _I(center[1] - eps, center[1] + eps)
            R = (_I(eps) * codac.sqrt(_I(2.0))).ub()
            dlo, dhi = _dist_range(X, Y, goal)
            rest = self._terms(X, Y, goal, P, hessian=False, skip=pole)
            if dlo > 0 and rest is not None:
                own = f.eval(_NATURAL, codac.IntervalVector([[0.0, R], [dlo, dhi], [-1.0, 1.0]]),
                             P)
                norm = codac.sqrt(codac.sqr(rest[0]) + codac.sqr(rest[1]))
                s = own.ub()
                # e_r . grad(own terms) <= s / rho^m <= s / R^m for 0 < rho <= R.
                pull = ((_I(-s) / codac.pow(_I(R), m)).lb() if m else -s) if s < 0 else 0.0
                if norm.ub() < pull:
                    return eps, ""
                # A bounded profile (m = 0): |grad(own)| <= |dP/drho| + |dP/dd|, which the
                # enclosure over e_r . e_g in [-1, 1] bounds; a rest stronger than that leaves
                # no zero either (nor 0 in the generalised gradient at the centre).
                if m == 0 and norm.lb() > own.mag():
                    return eps, ""
            eps /= 2
        return None, f"no zero-free disc proved around the pole at {list(center)}"

    def excluded(self, X: _I, Y: _I) -> bool:
        """Whether the box lies outside the domain (never, for the additive families)."""
        return False


@interval_class
class _NavigationModel:
    """The navigation function over (arena box x kappa interval), on its scale-free map."""

    def __init__(self, scenario, names: tuple[str, ...]):
        from dataclasses import replace

        from apfcheck.potential import PotentialModel
        from apfcheck.potential.families import navigation_scale_free_map

        for n in names:
            if n != "kappa":
                raise InvalidArgument(f"param {n}: potential.repulsive = 'navigation-function' "
                                      f"does not use potential.{n}; vary kappa")
        model = PotentialModel.from_scenario(scenario)
        x, y, gx, gy = model.symbols
        kappa = sp.Symbol("_p_kappa", positive=True)
        fam = replace(model.family, kappa=kappa)
        self.names = names
        self.family = model.family
        inputs = [(x, y), (gx, gy), (kappa,)]
        # Clipped on the sphere factors: over a box across an obstacle's circle, an
        # enclosure of F on the box's part in the free space.
        self._field = compile_function(
            navigation_scale_free_map(fam, x, y, gx, gy, clipped=True), inputs)
        F = navigation_scale_free_map(fam, x, y, gx, gy)
        # At a zero of F, Hess U = c DF with c > 0: det DF < 0 there means a saddle.
        self._jacobian = compile_function(
            [sp.diff(F[0], x), sp.diff(F[0], y), sp.diff(F[1], x), sp.diff(F[1], y)], inputs)
        self.obstacles = tuple(((float(c[0]), float(c[1])), float(r))
                               for c, r in model.family.obstacles)

    def param_box(self, params: Mapping[str, tuple[float, float]]) -> codac.IntervalVector:
        return codac.IntervalVector([list(params[n]) for n in self.names])

    def excluded(self, X: _I, Y: _I) -> bool:
        """Whether the box lies inside an obstacle (outside the free space)."""
        return any(_box_inside_disc(X, Y, c, r) for c, r in self.obstacles)

    def gradient(self, X, Y, goal, P):
        v = self._field.eval(_NATURAL, _box(X, Y), _point(goal), P)
        return v[0], v[1]

    def hessian_det(self, X, Y, goal, P):
        v = self._jacobian.eval(_NATURAL, _box(X, Y), _point(goal), P)
        return v[0] * v[3] - v[1] * v[2]

    def poles(self) -> tuple:
        return ()

    def hole(self, pole, goal, P):  # pragma: no cover - no poles
        return None, "no poles"


def region_model(scenario, names: Sequence[str]):
    """The interval model ``pave`` certifies on: the scenario's own potential, compiled with
    the parameters ``names`` as interval inputs.

    Raises :class:`~apfcheck.errors.InvalidArgument` (naming the parameter and the family)
    when the scenario's potential does not use a parameter.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> m = region_model(load_scenario("paper"), ("k_rep",))
    >>> len(m.poles())
    2
    """
    names = tuple(names)
    if scenario.potential.repulsive == "navigation-function":
        return _NavigationModel(scenario, names)
    return _AdditiveModel(scenario, names)


def _box_inside_disc(X: _I, Y: _I, c, r: float) -> bool:
    fx = max(abs(X.lb() - c[0]), abs(X.ub() - c[0]))
    fy = max(abs(Y.lb() - c[1]), abs(Y.ub() - c[1]))
    return math.hypot(fx, fy) < r


def certify_box(scenario, goal, params: Mapping[str, tuple[float, float]], *,
                goal_radius: float, min_width: float = 5e-4, max_boxes: int = 20_000,
                model=None) -> tuple[bool, str, int]:
    """Whether, for every parameter in ``params``, every critical point of U for ``goal``
    outside the disc of ``goal_radius`` is a saddle.

    ``model`` is :func:`region_model` for ``scenario`` and the names of ``params`` (built
    here when not given; ``pave`` builds it once). Returns ``(proved, detail, boxes)``:
    ``proved`` is False when a pole got no zero-free disc, an arena box narrower than
    ``min_width`` stayed undecided, or ``max_boxes`` ran out (``pave`` passes its settings'
    ``region_max_boxes``; the detail names that field).
    """
    # SymPy work (building the model) stays outside codac's rounding mode.
    model = model if model is not None else region_model(scenario, tuple(params))
    return _certify(model, scenario.arena.bounds, goal, params, goal_radius=goal_radius,
                    min_width=min_width, max_boxes=max_boxes)


@with_interval_rounding
def _certify(model, bounds, goal, params, *, goal_radius: float, min_width: float,
             max_boxes: int) -> tuple[bool, str, int]:
    P = model.param_box(params)
    goal = (float(goal[0]), float(goal[1]))
    holes = []
    for pole in model.poles():
        center = pole[0]
        if _box_inside_disc(_I(center[0]), _I(center[1]), goal, goal_radius):
            continue  # the pole lies in the goal's ball, which is not searched
        r, why = model.hole(pole, goal, P)
        if r is None:
            return False, why, 0
        holes.append((center, r))
    xmin, xmax, ymin, ymax = bounds
    stack = [(_I(xmin, xmax), _I(ymin, ymax))]
    n = 0
    while stack:
        X, Y = stack.pop()
        n += 1
        if n > max_boxes:
            return False, f"arena box budget region_max_boxes={max_boxes} exhausted", n
        if _box_inside_disc(X, Y, goal, goal_radius) or model.excluded(X, Y):
            continue
        if any(_box_inside_disc(X, Y, c, r) for c, r in holes):
            continue
        g = model.gradient(X, Y, goal, P)
        if g is not None and not (g[0].contains(0.0) and g[1].contains(0.0)):
            continue
        if g is not None:
            det = model.hessian_det(X, Y, goal, P)
            if det is not None and det.ub() < 0:
                continue  # every zero in here is a saddle
        if X.diam() < min_width and Y.diam() < min_width:
            return False, (f"arena box x in [{X.lb():.4g}, {X.ub():.4g}], y in "
                           f"[{Y.lb():.4g}, {Y.ub():.4g}] undecided"), n
        if X.diam() >= Y.diam():
            m = X.mid()
            stack += [(_I(X.lb(), m), Y), (_I(m, X.ub()), Y)]
        else:
            m = Y.mid()
            stack += [(X, _I(Y.lb(), m)), (X, _I(m, Y.ub()))]
    return True, f"{n} arena boxes, {len(holes)} pole discs", n


def _refute_at(base_doc, scenario_name, goals, values: Mapping[str, float], settings):
    """A certified, re-validated false minimum at parameter ``values``, or None."""
    import numpy as np

    from apfcheck.equilibria import find_critical_points
    from apfcheck.equilibria.basins import goal_radius, is_goal_like
    from apfcheck.sweep.params import point_scenario

    s = point_scenario(base_doc, {f"potential.{k}": v for k, v in values.items()})
    for spec, goal in goals:
        rep = find_critical_points(s, goal, settings=settings)
        r = goal_radius(s, goal)
        for cp in rep.others():
            if not (cp.certified and cp.revalidated):
                continue
            if (cp.ring is not None or cp.type == "minimum") and not is_goal_like(
                    cp, np.asarray(goal, float), r):
                where = (f"ring of radius {cp.ring.radius:.6g}" if cp.ring is not None
                         else f"minimum at ({cp.point[0]:.6f}, {cp.point[1]:.6f})")
                return {"goal": spec, "type": "ring" if cp.ring is not None else cp.type,
                        "point": [float(cp.point[0]), float(cp.point[1])],
                        "text": f"goal {spec}: certified {where}"}
    return None


def _test_point(box: Mapping[str, tuple[float, float]]) -> dict[str, float] | None:
    """Where a box is tested for a counterexample: its centre, with ``kappa`` (an integer in
    a scenario) at the nearest integer inside the box; None when the box holds none."""
    out = {}
    for k, (lo, hi) in box.items():
        v = (lo + hi) / 2
        if k == "kappa":
            v = float(round(v))
            if not lo <= v <= hi:
                v = float(math.ceil(lo))
                if v > hi:
                    return None
        out[k] = v
    return out


def pave(scenario, domain: Mapping[str, tuple[float, float]], *, depth: int = 4,
         goals: Sequence[str] | None = None, settings=None, refute: bool = True,
         min_width: float = 5e-4) -> Paving:
    """Pave ``domain`` (1 or 2 of :data:`REGION_PARAMS`, each ``(lo, hi)``) for ``scenario``.

    Parameters
    ----------
    scenario
        The base scenario; its other keys stay fixed.
    domain
        Parameter box, e.g. ``{"k_rep": (0.1, 0.4), "rho0": (0.15, 0.3)}``.
    depth
        Splits per axis at most: a box at depth ``depth`` is ``2^-depth`` of the domain's width.
    goals
        Goal specs (``fire:K``, ``dock``); default every goal of the scenario.
    settings
        Budget profile (default ``quick``): ``region_max_boxes`` bounds the arena paving of
        each (parameter box, goal), and the refutations at the depth limit run
        :func:`~apfcheck.equilibria.find_critical_points` with these settings.
    refute
        At the depth limit, look for a certified false minimum at the box centre.

    Examples
    --------
    >>> from apfcheck.scenario import parse
    >>> s = parse({"name": "one-tree", "trees": [{"center": [0.0, 0.0], "radius": 0.05}],
    ...            "robots": {"count": 1, "battery": [80]}, "dock": {"center": [0.8, 0.0]}})
    >>> p = pave(s, {"k_rep": (0.155, 0.3)}, depth=0, refute=False)
    >>> [b.status.value for b in p.boxes]
    ['proved']
    """
    from apfcheck.equilibria import resolve_goal, scenario_goals
    from apfcheck.equilibria.basins import goal_radius
    from apfcheck.scenario.io import _to_document
    from apfcheck.settings import get_profile

    if not 1 <= len(domain) <= 2:
        raise InvalidArgument(f"domain: expected 1 or 2 parameters, got {list(domain)}")
    for k, (lo, hi) in domain.items():
        if k not in REGION_PARAMS:
            raise InvalidArgument(f"domain: parameter {k!r} is not one of "
                                  f"{', '.join(REGION_PARAMS)}")
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise InvalidArgument(f"domain {k}: expected 0 < LO < HI, got {lo}:{hi}")
        if k == "kappa" and lo < 1:
            raise InvalidArgument(f"domain kappa: expected 1 <= LO < HI, got {lo}:{hi}")
    if not 0 <= depth <= 12:
        raise InvalidArgument(f"depth: expected 0..12, got {depth}")
    # Compiled once for the whole paving; refuses a parameter the potential does not use.
    model = region_model(scenario, tuple(domain))
    settings = settings or get_profile("quick")
    all_goals = scenario_goals(scenario)
    chosen = ([(g, resolve_goal(scenario, g)) for g in goals] if goals else list(all_goals))
    base_doc = _to_document(scenario)
    t0 = time.perf_counter()
    names = tuple(domain)
    leaves: list[PavingBox] = []
    stats = {"boxes_examined": 0, "arena_boxes": 0, "refutation_runs": 0}

    def visit(box: dict[str, tuple[float, float]], level: int) -> None:
        stats["boxes_examined"] += 1
        details = []
        ok = True
        for spec, goal in chosen:
            proved, detail, n = certify_box(scenario, goal, box,
                                            goal_radius=goal_radius(scenario, goal),
                                            min_width=min_width,
                                            max_boxes=settings.region_max_boxes, model=model)
            stats["arena_boxes"] += n
            details.append(f"{spec}: {detail}")
            if not proved:
                ok = False
                break
        if ok:
            leaves.append(PavingBox(dict(box), PavingStatus.PROVED, level, "; ".join(details)))
            return
        if level < depth:
            axes = [(k, (lo, hi), (lo + hi) / 2) for k, (lo, hi) in box.items()]
            halves = [[(k, (lo, m)), (k, (m, hi))] for k, (lo, hi), m in axes]
            import itertools

            for combo in itertools.product(*halves):
                visit(dict(combo), level + 1)
            return
        centre = _test_point(box)
        if refute and centre is not None:
            stats["refutation_runs"] += 1
            found = _refute_at(base_doc, scenario.name, chosen, centre, settings)
            if found is not None:
                leaves.append(PavingBox(dict(box), PavingStatus.REFUTED, level, found["text"],
                                        centre, found))
                return
        leaves.append(PavingBox(dict(box), PavingStatus.UNDECIDED, level, "; ".join(details)))

    visit({k: (float(lo), float(hi)) for k, (lo, hi) in domain.items()}, 0)
    stats["seconds"] = round(time.perf_counter() - t0, 3)
    return Paving(scenario.name, tuple(s for s, _ in chosen), names,
                  {k: (float(lo), float(hi)) for k, (lo, hi) in domain.items()}, depth,
                  tuple(leaves), stats=stats,
                  base={k: float(getattr(scenario.potential, k)) for k in names})
