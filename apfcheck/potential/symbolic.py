"""SymPy construction of the APF potentials: the one source of truth for every formula.

A gradient, Hessian or Lyapunov derivative anywhere in apfcheck is taken from the expressions
built here, or from code compiled from them (:mod:`apfcheck.potential.compile`). All scenario
numbers enter as exact rationals (the decimal the TOML file shows), so a witness can be
re-evaluated exactly.

By default the repulsive term follows eq. (2) of the paper:

    U_rep = k_rep/2 * (1/rho - 1/rho0)**2   if rho <= rho0,   0 otherwise,

with rho the distance to the repeller's centre (``distance="center"``) or the gap between the
two bodies (``distance="surface"``). A scenario may choose another family
(``[potential] attractive / repulsive``); the formulas and their sources are in
:mod:`apfcheck.potential.families`, and :class:`PotentialModel` builds whichever was chosen.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import sympy as sp

from apfcheck.errors import InvalidArgument
from apfcheck.potential.compile import CasadiPotential, NumpyPotential, template_gradient_hessian
from apfcheck.potential.families import (
    Family,
    attractive_term,
    navigation_function,
    repulsive_family_term,
)
from apfcheck.scenario.model import Scenario

__all__ = [
    "JointPotentialModel",
    "PotentialModel",
    "Repeller",
    "exact",
    "repulsive_term",
    "static_repellers",
]


_DEFAULT_FAMILY = Family()


def exact(value: float | int | str) -> sp.Rational:
    """The exact rational a scenario number stands for (its shortest decimal repr).

    Examples
    --------
    >>> exact(0.1)
    1/10
    >>> exact(0.100368)
    6273/62500
    """
    if isinstance(value, str):
        return sp.Rational(value)
    return sp.Rational(repr(float(value)))


@dataclass(frozen=True)
class Repeller:
    """One repulsive term: a body at ``center`` felt within ``rho0`` of it.

    ``bodies`` lists the radii whose sum is subtracted from the centre distance to get rho:
    none for ``distance="center"``, both body radii for ``distance="surface"``. They are kept
    apart so the exact offset is the sum of the decimals, not of their binary floats.
    ``kind`` is ``tree``, ``fire`` or ``parked`` (a stationary robot).
    """

    kind: str
    index: int
    center: tuple[float, float]
    rho0: float
    bodies: tuple[float, ...] = ()

    @property
    def exact_offset(self) -> sp.Rational:
        """Exact distance offset, the sum of the body radii as decimals."""
        return sp.Add(*(exact(b) for b in self.bodies)) if self.bodies else sp.Integer(0)

    @property
    def offset(self) -> float:
        """The offset as a float (for numerics)."""
        return float(self.exact_offset)

    @property
    def label(self) -> str:
        """Readable name, e.g. ``tree 1`` or ``fire 2 (rho0=0.21)``."""
        base = f"{self.kind} {self.index + 1}"
        return f"{base} (rho0={self.rho0:g})" if self.kind == "fire" else base

    @property
    def pole_radius(self) -> float:
        """Centre distance at which rho = 0 and the potential blows up."""
        return self.offset


def _exact_input(value) -> sp.Expr:
    """SymPy numbers pass through unchanged; Fractions and ints stay exact; floats and strings
    become the decimal they show."""
    if isinstance(value, sp.Basic):
        return value
    if isinstance(value, int):
        return sp.Integer(value)
    numerator, denominator = getattr(value, "numerator", None), getattr(value, "denominator", None)
    if isinstance(numerator, int) and isinstance(denominator, int):
        return sp.Rational(numerator, denominator)
    return exact(value)


def static_repellers(scenario: Scenario, *, parked: Sequence[Sequence[float]] = ()
                     ) -> tuple[Repeller, ...]:
    """Every static repeller one robot feels in ``scenario``.

    Trees always repel; fires repel once per entry of ``potential.fire_rho0`` when
    ``potential.fires_repel`` is set; ``parked`` robot positions repel when
    ``potential.robots_repel`` is set.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> [r.label for r in static_repellers(load_scenario("paper-code"))][:5]
    ['tree 1', 'tree 2', 'tree 3', 'fire 1 (rho0=0.2)', 'fire 2 (rho0=0.2)']
    """
    pot = scenario.potential
    surface = pot.distance == "surface"
    r_robot = scenario.robots.radius
    out = [
        Repeller("tree", i, tuple(t.center), pot.rho0, (t.radius, r_robot) if surface else ())
        for i, t in enumerate(scenario.trees)
    ]
    if pot.fires_repel:
        # Fires have no body, so even in surface mode rho is the centre distance.
        out += [Repeller("fire", i, tuple(f.center), rho0)
                for rho0 in pot.fire_rho0 for i, f in enumerate(scenario.fires)]
    if pot.robots_repel:
        for i, p in enumerate(parked):
            if len(p) != 2:
                raise InvalidArgument(f"parked positions must be (x, y), got parked[{i}]={p!r}")
            out.append(Repeller("parked", i, (float(p[0]), float(p[1])), pot.rho0,
                                (r_robot, r_robot) if surface else ()))
    return tuple(out)


def repulsive_term(rho: sp.Expr, *, k_rep: sp.Expr, rho0: sp.Expr) -> sp.Piecewise:
    """Eq. (2): ``k_rep/2 (1/rho - 1/rho0)^2`` inside the influence radius, 0 outside.

    Examples
    --------
    >>> r = sp.Symbol("r", positive=True)
    >>> repulsive_term(r, k_rep=sp.Rational(3, 10), rho0=sp.Rational(1, 5))
    Piecewise((3*(-5 + 1/r)**2/20, r <= 1/5), (0, True))
    """
    return sp.Piecewise((k_rep / 2 * (1 / rho - 1 / rho0) ** 2, rho <= rho0), (0, True))


def _rho(x: sp.Expr, y: sp.Expr, cx: sp.Expr, cy: sp.Expr, offset: sp.Expr) -> sp.Expr:
    return sp.sqrt((x - cx) ** 2 + (y - cy) ** 2) - offset


@dataclass(frozen=True, eq=False)
class PotentialModel:
    """One robot's potential ``U(x, y; gx, gy)`` with the scenario's static repellers.

    The goal is symbolic, so one model (and one compiled function) serves every goal.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> m = PotentialModel.from_scenario(load_scenario("paper"))
    >>> len(m.repellers)
    2
    >>> m.value_at((0, 0), goal=(0.5, 0.5))
    1/4
    """

    k_att: sp.Rational
    k_rep: sp.Rational
    repellers: tuple[Repeller, ...]
    family: Family = _DEFAULT_FAMILY

    @classmethod
    def from_scenario(cls, scenario: Scenario, *, parked: Sequence[Sequence[float]] = ()
                      ) -> PotentialModel:
        """Build the model for ``scenario``'s static repellers (and ``parked`` robots)."""
        family = Family.from_scenario(scenario)
        repellers = (() if family.replaces_sum
                     else static_repellers(scenario, parked=parked))
        return cls(exact(scenario.potential.k_att), exact(scenario.potential.k_rep),
                   repellers, family)

    @property
    def notes(self) -> tuple[str, ...]:
        """What the chosen family changes, in words (empty for the paper's potential)."""
        if self.family.is_default:
            return ()
        out = [f"potential: {self.family.describe()}"]
        if self.family.replaces_sum:
            out.append("k_att, k_rep, rho0 and the fire and robot repellers are not used; "
                       "the trees and the arena's circumscribed disc are the spheres")
        return tuple(out)

    @cached_property
    def symbols(self) -> tuple[sp.Symbol, sp.Symbol, sp.Symbol, sp.Symbol]:
        """``(x, y, gx, gy)``: position and goal."""
        return sp.symbols("x y gx gy", real=True)

    @cached_property
    def attractive(self) -> sp.Expr:
        """The attraction; by default eq. (18): ``k_att/2 ((x - gx)^2 + (y - gy)^2)``."""
        x, y, gx, gy = self.symbols
        return attractive_term(self.family, (x - gx) ** 2 + (y - gy) ** 2, k_att=self.k_att)

    @cached_property
    def goal_distance(self) -> sp.Expr:
        """``d_goal = |q - goal|``."""
        x, y, gx, gy = self.symbols
        return sp.sqrt((x - gx) ** 2 + (y - gy) ** 2)

    def rho(self, rep: Repeller) -> sp.Expr:
        """rho of one repeller as an expression in ``x, y``."""
        x, y, _, _ = self.symbols
        return _rho(x, y, exact(rep.center[0]), exact(rep.center[1]), rep.exact_offset)

    @cached_property
    def repulsive_terms(self) -> tuple[sp.Expr, ...]:
        """One repulsive term per repeller (eq. (2) by default), in the order of
        :attr:`repellers`."""
        if self.family.repulsive == "khatib":
            return tuple(repulsive_term(self.rho(r), k_rep=self.k_rep, rho0=exact(r.rho0))
                         for r in self.repellers)
        return tuple(repulsive_family_term(self.family, self.rho(r), k_rep=self.k_rep,
                                           rho0=exact(r.rho0), d_goal=self.goal_distance)
                     for r in self.repellers)

    @cached_property
    def repulsive(self) -> sp.Expr:
        """Sum of the repulsive terms."""
        return sp.Add(*self.repulsive_terms)

    @cached_property
    def expr(self) -> sp.Expr:
        """Total potential ``U = U_att + sum U_rep`` (or the navigation function alone)."""
        if self.family.replaces_sum:
            return navigation_function(self.family, *self.symbols)
        return self.attractive + self.repulsive

    @cached_property
    def gradient(self) -> sp.Matrix:
        """``grad U`` with respect to ``(x, y)``, a 2x1 matrix."""
        x, y, _, _ = self.symbols
        if self.parametric is None:
            return sp.Matrix([sp.diff(self.expr, x), sp.diff(self.expr, y)])
        return self.template_derivatives[0].xreplace(self._bindings)

    @cached_property
    def hessian(self) -> sp.Matrix:
        """Hessian of ``U`` with respect to ``(x, y)``, wherever U is twice differentiable."""
        x, y, _, _ = self.symbols
        if self.parametric is None:
            return sp.hessian(self.expr, (x, y))
        return self.template_derivatives[1].xreplace(self._bindings)

    @property
    def _bindings(self) -> dict[sp.Symbol, sp.Expr]:
        _, syms, vals = self.parametric
        return dict(zip(syms, vals, strict=True))

    @property
    def template_derivatives(self) -> tuple[sp.Matrix, sp.Matrix]:
        """Gradient and Hessian of the :attr:`parametric` template (differentiated once per
        template, then shared: differentiation is most of the cost of a new model, and
        binding the numbers afterwards gives the same derivatives as differentiating
        :attr:`expr`, whose numbers are constants)."""
        template, _, _ = self.parametric
        x, y, _, _ = self.symbols
        return template_gradient_hessian(x, y, template)

    def substitutions(self, point: Sequence, goal: Sequence) -> dict[sp.Symbol, sp.Expr]:
        """Exact substitution map for a point and a goal given as numbers or SymPy values."""
        x, y, gx, gy = self.symbols
        conv = [_exact_input(v) for v in (*point, *goal)]
        return dict(zip((x, y, gx, gy), conv, strict=True))

    def value_at(self, point: Sequence, *, goal: Sequence) -> sp.Expr:
        """Exact ``U`` at ``point`` for ``goal`` (rationals in, algebraic numbers out)."""
        return sp.radsimp(self.expr.subs(self.substitutions(point, goal)))

    def gradient_at(self, point: Sequence, *, goal: Sequence) -> sp.Matrix:
        """Exact ``grad U`` at ``point`` for ``goal``."""
        return self.gradient.subs(self.substitutions(point, goal)).applyfunc(sp.radsimp)

    @cached_property
    def parametric(self) -> tuple[sp.Expr, tuple[sp.Symbol, ...], tuple[sp.Expr, ...]] | None:
        """:attr:`expr` with its parameters as symbols: ``(template, symbols, values)``.

        The gains, every repeller's centre and rho0 (and its body offset, in surface mode)
        become symbols, so the template depends only on the scenario's structure (counts,
        families, distance mode), and ``template.subs(zip(symbols, values))`` is
        :attr:`expr`. Scenarios that differ only in those numbers (a parameter sweep) share
        one template and therefore one compilation. None for the navigation function, whose
        trees enter through a product that is compiled as it is.

        Examples
        --------
        >>> from apfcheck.scenario import load_scenario
        >>> m = PotentialModel.from_scenario(load_scenario("paper"))
        >>> tpl, syms, vals = m.parametric
        >>> sp.simplify(tpl.subs(dict(zip(syms, vals))) - m.expr)
        0
        """
        if self.family.replaces_sum:
            return None
        x, y, gx, gy = self.symbols
        ka, kr = sp.symbols("_k_att _k_rep", real=True)
        syms: list[sp.Symbol] = [ka, kr]
        vals: list[sp.Expr] = [self.k_att, self.k_rep]
        total = attractive_term(self.family, (x - gx) ** 2 + (y - gy) ** 2, k_att=ka)
        d_goal = sp.sqrt((x - gx) ** 2 + (y - gy) ** 2)
        for i, r in enumerate(self.repellers):
            cx, cy, r0 = sp.symbols(f"_cx{i} _cy{i} _rho0_{i}", real=True)
            syms += [cx, cy, r0]
            vals += [exact(r.center[0]), exact(r.center[1]), exact(r.rho0)]
            offset = r.exact_offset
            if offset != 0:
                off = sp.Symbol(f"_off{i}", real=True)
                syms.append(off)
                vals.append(offset)
                offset = off
            total += self._term(_rho(x, y, cx, cy, offset), k_rep=kr, rho0=r0, d_goal=d_goal)
        return total, tuple(syms), tuple(vals)

    def _term(self, rho: sp.Expr, *, k_rep: sp.Expr, rho0: sp.Expr, d_goal: sp.Expr
              ) -> sp.Expr:
        # One repeller's term of the template; :attr:`parametric` and
        # :attr:`repulsive_profile` both build it here, so they cannot disagree.
        if self.family.repulsive == "khatib":
            return repulsive_term(rho, k_rep=k_rep, rho0=rho0)
        return repulsive_family_term(self.family, rho, k_rep=k_rep, rho0=rho0, d_goal=d_goal)

    @cached_property
    def repulsive_profile(self) -> tuple[sp.Expr, tuple[sp.Symbol, ...]] | None:
        """One repeller's term of :attr:`parametric` as a function of symbols.

        Returns ``(term, (rho, d_goal, k_rep, rho0))``: the term with ``rho`` (distance to the
        repeller, minus its offset) and ``d_goal`` (distance to the goal) as positive symbols
        and the template's own ``_k_rep`` and a ``_rho0`` symbol as its gains; substituting a
        repeller's rho and rho0 gives its term of the template. None for the navigation
        function. Interval code uses it for bounds near a pole, where rho is the natural
        variable (:mod:`apfcheck.sweep.region`).

        Examples
        --------
        >>> from apfcheck.scenario import load_scenario
        >>> m = PotentialModel.from_scenario(load_scenario("paper"))
        >>> term, (rho, d_goal, k_rep, rho0) = m.repulsive_profile
        >>> term.subs({rho: 1, k_rep: 2, rho0: 2}), term.subs({rho: 3, k_rep: 2, rho0: 2})
        (1/4, 0)
        """
        if self.family.replaces_sum:
            return None
        rho, d_goal = sp.symbols("rho d_goal", positive=True)
        kr, r0 = sp.symbols("_k_rep _rho0", real=True)
        return self._term(rho, k_rep=kr, rho0=r0, d_goal=d_goal), (rho, d_goal, kr, r0)

    @cached_property
    def numpy(self):
        """Vectorised numpy functions compiled from :attr:`expr` (see ``NumpyPotential``)."""
        return NumpyPotential.from_model(self)

    @cached_property
    def casadi(self):
        """CasADi functions compiled from :attr:`expr` (see ``CasadiPotential``)."""
        return CasadiPotential.from_model(self)


@dataclass(frozen=True, eq=False)
class JointPotentialModel:
    """The N-robot potential with robot-robot repulsion.

    ``U = sum_i [U_att(q_i; g_i) + sum_static U_rep(q_i)] + sum_{i<j} U_rep(rho_ij)``.
    Each pair enters once, so ``-grad_{q_i} U`` is exactly robot i's APF force.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> jm = JointPotentialModel.from_scenario(load_scenario("paper"), n_robots=2)
    >>> len(jm.positions), len(jm.pair_terms)
    (4, 1)
    """

    single: PotentialModel
    n_robots: int
    robots_repel: bool
    pair_rho0: sp.Rational
    pair_offset: sp.Rational

    @classmethod
    def from_scenario(cls, scenario: Scenario, *, n_robots: int | None = None
                      ) -> JointPotentialModel:
        """Build the joint model for ``n_robots`` robots (default: ``robots.count``)."""
        n = scenario.robots.count if n_robots is None else n_robots
        if not isinstance(n, int) or n < 1:
            raise InvalidArgument(f"n_robots must be a positive int, got n_robots={n!r}")
        pot = scenario.potential
        r = exact(scenario.robots.radius)
        offset = 2 * r if pot.distance == "surface" else sp.Integer(0)
        single = PotentialModel.from_scenario(scenario)
        repel = pot.robots_repel and not single.family.replaces_sum
        if repel and n > 1 and not single.family.radial:
            raise InvalidArgument(
                f"the joint potential needs a repulsion symmetric between robots; "
                f"repulsive={pot.repulsive!r} depends on each robot's own goal")
        return cls(single, n, repel, exact(pot.rho0), offset)

    @cached_property
    def positions(self) -> tuple[sp.Symbol, ...]:
        """``(x0, y0, x1, y1, ...)``."""
        return sp.symbols(" ".join(f"x{i} y{i}" for i in range(self.n_robots)), real=True)

    @cached_property
    def goals(self) -> tuple[sp.Symbol, ...]:
        """``(gx0, gy0, gx1, gy1, ...)``."""
        return sp.symbols(" ".join(f"gx{i} gy{i}" for i in range(self.n_robots)), real=True)

    @cached_property
    def pair_terms(self) -> tuple[sp.Expr, ...]:
        """One robot-robot term per unordered pair (empty when robots do not repel)."""
        if not self.robots_repel:
            return ()
        q = self.positions
        terms = []
        for i in range(self.n_robots):
            for j in range(i + 1, self.n_robots):
                rho = _rho(q[2 * i], q[2 * i + 1], q[2 * j], q[2 * j + 1], self.pair_offset)
                if self.single.family.repulsive == "khatib":
                    terms.append(repulsive_term(rho, k_rep=self.single.k_rep,
                                                rho0=self.pair_rho0))
                else:  # radial (checked in from_scenario): d_goal does not occur
                    terms.append(repulsive_family_term(
                        self.single.family, rho, k_rep=self.single.k_rep, rho0=self.pair_rho0,
                        d_goal=sp.Integer(0)))
        return tuple(terms)

    @cached_property
    def expr(self) -> sp.Expr:
        """The joint potential."""
        x, y, gx, gy = self.single.symbols
        q, g = self.positions, self.goals
        per_robot = [self.single.expr.subs({x: q[2 * i], y: q[2 * i + 1],
                                            gx: g[2 * i], gy: g[2 * i + 1]}, simultaneous=True)
                     for i in range(self.n_robots)]
        return sp.Add(*per_robot, *self.pair_terms)

    @cached_property
    def gradient(self) -> sp.Matrix:
        """Gradient with respect to all positions, a (2N)x1 matrix."""
        return sp.Matrix([sp.diff(self.expr, v) for v in self.positions])

    @cached_property
    def hessian(self) -> sp.Matrix:
        """(2N)x(2N) Hessian with respect to all positions."""
        return sp.hessian(self.expr, self.positions)

    @cached_property
    def numpy(self):
        """Vectorised numpy functions compiled from :attr:`expr`."""
        return NumpyPotential.from_joint(self)

    @cached_property
    def casadi(self):
        """CasADi functions compiled from :attr:`expr`."""
        return CasadiPotential.from_joint(self)
