"""The potential families a scenario may choose, as SymPy formulas (with their sources).

``[potential] attractive`` picks the attraction, ``repulsive`` the repulsion; the defaults are
the paper's eq. (18) and eq. (2). Every other module takes the formulas from here through
:class:`~apfcheck.potential.PotentialModel`; nothing restates them. ``d`` is the distance to
the goal, ``rho`` the distance to a repeller (centre or surface, ``potential.distance``).

Attraction
    ``quadratic``        ``k_att/2 d^2`` (Khatib 1986; the paper's eq. 18).
    ``conic``            ``k_att d``: constant pull ``k_att``, not differentiable at the goal
                         (Latombe 1991, *Robot Motion Planning*, ch. 7; Choset et al. 2005,
                         *Principles of Robot Motion*, sec. 4.1).
    ``quadratic-conic``  ``k_att/2 d^2`` for ``d <= d*``, ``d* k_att d - k_att/2 d*^2`` beyond
                         (``d* = switch_distance``; C^1; Choset et al. 2005, eq. 4.2).

Repulsion (one term per repeller, summed)
    ``khatib``       ``k_rep/2 (1/rho - 1/rho0)^2`` for ``rho <= rho0``, else 0
                     (Khatib 1986, *Int. J. Robotics Research* 5(1); the paper's eq. 2).
    ``ge-cui``       ``k_rep/2 (1/rho - 1/rho0)^2 d^n`` for ``rho <= rho0``, else 0: the
                     goal-aware term that vanishes at the goal, so a goal near an obstacle
                     stays the minimum (Ge & Cui 2000, *IEEE Trans. Robotics and Automation*
                     16(5), eq. 6).
    ``exponential``  ``gain exp(-rho/length)``: a smooth barrier with no pole and no cut-off
                     (``rho0`` is not used); a common textbook variant, not from one paper.
    ``expression``   the scenario's own ``expression`` in ``rho, rho0, k_rep, d_goal``, taken
                     exactly as written (write a cut-off with ``piecewise`` if you want one),
                     with ``min``, ``max`` and ``abs`` as the ``Piecewise`` they stand for
                     (:func:`apfcheck.expr.piecewise_form`), so derivatives stay piecewise.

Navigation function (replaces the sum of attraction and repulsion)
    ``navigation-function``  Rimon & Koditschek 1992 (*IEEE Trans. Robotics and Automation*
    8(5)), sphere world: ``U = gamma / (gamma^kappa + beta)^(1/kappa)`` with ``gamma = d^2``,
    ``beta = beta_0 prod_i beta_i``, ``beta_i = |q - c_i|^2 - r_i^2`` for every tree (radius
    plus the robot's radius when ``distance = "surface"``) and ``beta_0 = R^2 - |q - c_0|^2``
    for the arena's circumscribed disc. ``k_att``, ``k_rep``, ``rho0`` and the fire and robot
    repellers are not used. For ``kappa`` above a bound that depends on the geometry, U has
    exactly one minimum (the goal) and one saddle per obstacle.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import sympy as sp

__all__ = ["EXPRESSION_VARIABLES", "Family", "attractive_term", "expression_symbols",
           "navigation_function", "navigation_gradient_clipped", "navigation_parts",
           "navigation_scale_free_map", "repulsive_family_term"]


#: The variables an ``expression`` repulsion may use.
EXPRESSION_VARIABLES = ("rho", "rho0", "k_rep", "d_goal")


def expression_symbols() -> dict[str, sp.Symbol]:
    """The SymPy symbols of the ``expression`` family's variables (all positive)."""
    return {name: sp.Symbol(name, positive=True) for name in EXPRESSION_VARIABLES}


def _exact(value) -> sp.Rational:
    return sp.Rational(repr(float(value)))


@dataclass(frozen=True)
class Family:
    """Which formulas a potential uses, with their exact parameters.

    ``obstacles`` (centre, radius) and ``world`` (centre, squared radius) are only used by the
    navigation function.
    """

    attractive: str = "quadratic"
    switch_distance: sp.Rational | None = None
    repulsive: str = "khatib"
    n: sp.Rational | None = None
    gain: sp.Rational | None = None
    length: sp.Rational | None = None
    kappa: sp.Rational | None = None
    expression: str | None = None
    obstacles: tuple[tuple[tuple[sp.Rational, sp.Rational], sp.Rational], ...] = ()
    world: tuple[tuple[sp.Rational, sp.Rational], sp.Rational] | None = None

    @classmethod
    def from_scenario(cls, scenario) -> Family:
        """The family a validated scenario chose (exact rationals throughout)."""
        pot = scenario.potential

        def ex(v):
            return None if v is None else _exact(v)

        obstacles: tuple = ()
        world = None
        if pot.repulsive == "navigation-function":
            extra = _exact(scenario.robots.radius) if pot.distance == "surface" else 0
            obstacles = tuple(((_exact(t.center[0]), _exact(t.center[1])),
                               _exact(t.radius) + extra) for t in scenario.trees)
            xmin, xmax, ymin, ymax = (_exact(b) for b in scenario.arena.bounds)
            world = (((xmin + xmax) / 2, (ymin + ymax) / 2),
                     ((xmax - xmin) ** 2 + (ymax - ymin) ** 2) / 4)
        return cls(pot.attractive, ex(pot.switch_distance), pot.repulsive, ex(pot.n),
                   ex(pot.gain), ex(pot.length), ex(pot.kappa), pot.expression, obstacles,
                   world)

    @property
    def is_default(self) -> bool:
        """Quadratic attraction with Khatib repulsion (the paper's potential)."""
        return self.attractive == "quadratic" and self.repulsive == "khatib"

    @property
    def replaces_sum(self) -> bool:
        """Whether U is one function (navigation function) rather than a sum of terms."""
        return self.repulsive == "navigation-function"

    @property
    def radial(self) -> bool:
        """Whether each repulsive term is a function of rho alone (no goal dependence)."""
        if self.repulsive in ("khatib", "exponential"):
            return True
        if self.repulsive == "expression":
            return "d_goal" not in self.parsed_expression.variables
        return False

    @cached_property
    def parsed_expression(self):
        """The ``expression`` family's formula, parsed by the restricted grammar."""
        from apfcheck.expr import parse_expression
        return parse_expression(self.expression, key="potential.expression",
                                variables=expression_symbols())

    def describe(self) -> str:
        """One line naming the families, e.g. ``quadratic attraction + ge-cui (n=2)``."""
        if self.replaces_sum:
            return (f"navigation function (Rimon-Koditschek, kappa={self.kappa}); it replaces "
                    "the sum of attraction and repulsion")
        params = {"ge-cui": f" (n={self.n})", "exponential": f" (gain={self.gain}, "
                  f"length={self.length})", "expression": f" ({self.expression})"}
        att = self.attractive + (f" (switch_distance={self.switch_distance})"
                                 if self.switch_distance is not None else "")
        return f"{att} attraction + {self.repulsive}{params.get(self.repulsive, '')} repulsion"


def attractive_term(family: Family, d2: sp.Expr, *, k_att: sp.Expr) -> sp.Expr:
    """The attraction as a function of the squared goal distance ``d2``.

    Examples
    --------
    >>> d2 = sp.Symbol("d2", nonnegative=True)
    >>> attractive_term(Family(), d2, k_att=sp.Integer(2))
    d2
    >>> attractive_term(Family(attractive="conic"), d2, k_att=sp.Integer(2))
    2*sqrt(d2)
    """
    if family.attractive == "quadratic":
        return k_att / 2 * d2
    d = sp.sqrt(d2)
    if family.attractive == "conic":
        return k_att * d
    s = family.switch_distance
    return sp.Piecewise((k_att / 2 * d2, d <= s), (s * k_att * d - k_att / 2 * s**2, True))


def repulsive_family_term(family: Family, rho: sp.Expr, *, k_rep: sp.Expr, rho0: sp.Expr,
                          d_goal: sp.Expr) -> sp.Expr:
    """One repeller's term for the additive families.

    Examples
    --------
    >>> r, d = sp.symbols("r d", positive=True)
    >>> repulsive_family_term(Family(repulsive="ge-cui", n=sp.Integer(2)), r, k_rep=sp.Integer(1),
    ...                       rho0=sp.Rational(1, 5), d_goal=d)
    Piecewise((d**2*(-5 + 1/r)**2/2, r <= 1/5), (0, True))
    """
    khatib = sp.Piecewise((k_rep / 2 * (1 / rho - 1 / rho0) ** 2, rho <= rho0), (0, True))
    if family.repulsive == "khatib":
        return khatib
    if family.repulsive == "ge-cui":
        return sp.Piecewise((k_rep / 2 * (1 / rho - 1 / rho0) ** 2 * d_goal ** family.n,
                             rho <= rho0), (0, True))
    if family.repulsive == "exponential":
        return family.gain * sp.exp(-rho / family.length)
    if family.repulsive == "expression":
        syms = expression_symbols()
        # min/max/abs as Piecewise: derivatives stay piecewise (no Heaviside/DiracDelta).
        return family.parsed_expression.lowered.subs(
            {syms["rho"]: rho, syms["rho0"]: rho0, syms["k_rep"]: k_rep,
             syms["d_goal"]: d_goal}, simultaneous=True)
    raise ValueError(f"{family.repulsive!r} is not an additive repulsion")


def navigation_function(family: Family, x: sp.Expr, y: sp.Expr, gx: sp.Expr, gy: sp.Expr,
                        *, extra_obstacles: Sequence = ()) -> sp.Expr:
    """Rimon-Koditschek's ``gamma / (gamma^kappa + beta)^(1/kappa)`` for the sphere world.

    Examples
    --------
    >>> x, y = sp.symbols("x y", real=True)
    >>> f = Family(repulsive="navigation-function", kappa=sp.Integer(2),
    ...            world=((0, 0), sp.Integer(4)))
    >>> navigation_function(f, x, y, 0, 0).subs({x: 1, y: 0})
    1/2
    """
    gamma, factors = navigation_parts(family, x, y, gx, gy, extra_obstacles=extra_obstacles)
    beta = factors[0]
    for f in factors[1:]:
        beta = beta * f
    k = family.kappa
    return gamma / (gamma**k + beta) ** (1 / k)


def navigation_parts(family: Family, x: sp.Expr, y: sp.Expr, gx: sp.Expr, gy: sp.Expr,
                     *, extra_obstacles: Sequence = ()) -> tuple[sp.Expr, list[sp.Expr]]:
    """``(gamma, [beta_0, beta_1, ...])``: the goal term and the sphere factors of the
    navigation function, whose product is ``beta`` (the world's ``beta_0`` first, then one
    factor per obstacle). :func:`navigation_function` and
    :func:`navigation_scale_free_map` are both built from these.

    Examples
    --------
    >>> x, y = sp.symbols("x y", real=True)
    >>> f = Family(repulsive="navigation-function", kappa=sp.Integer(2),
    ...            world=((0, 0), sp.Integer(4)), obstacles=(((1, 1), sp.Rational(1, 4)),))
    >>> gamma, factors = navigation_parts(f, x, y, 0, 0)
    >>> gamma, factors
    (x**2 + y**2, [-x**2 - y**2 + 4, (x - 1)**2 + (y - 1)**2 - 1/16])
    """
    gamma = (x - gx) ** 2 + (y - gy) ** 2
    (c0x, c0y), r0sq = family.world
    factors = [r0sq - (x - c0x) ** 2 - (y - c0y) ** 2]
    factors += [(x - cx) ** 2 + (y - cy) ** 2 - r**2
                for (cx, cy), r in (*family.obstacles, *extra_obstacles)]
    return gamma, factors


def navigation_scale_free_map(family: Family, x: sp.Expr, y: sp.Expr, gx: sp.Expr,
                              gy: sp.Expr, *, clipped: bool = False) -> list[sp.Expr]:
    """The polynomial map ``F = kappa beta grad(gamma) - gamma grad(beta)``, whose zeros on
    the free space are the navigation function's critical points.

    Differentiating ``U = gamma (gamma^kappa + beta)^(-1/kappa)`` gives
    ``grad U = (gamma^kappa + beta)^(-1/kappa - 1) / kappa * F``: the ``gamma^kappa`` terms
    cancel, and on the free space (``beta > 0``) the factor in front is positive, so F and
    grad U vanish together and point the same way. F does not flatten as kappa grows (kappa
    is only a coefficient), which is why the enumeration certifies on it.

    With ``clipped``, each sphere factor enters as ``max(beta_i, 0)`` where it multiplies
    (not in its own gradient): the same map on the free space, and over a box that straddles
    a sphere an enclosure of F on the box's part in the free space. The product rule is taken
    by SymPy from :func:`navigation_parts`.

    Examples
    --------
    >>> x, y = sp.symbols("x y", real=True)
    >>> f = Family(repulsive="navigation-function", kappa=sp.Integer(3),
    ...            world=((0, 0), sp.Integer(4)), obstacles=(((1, 1), sp.Rational(1, 4)),))
    >>> F = navigation_scale_free_map(f, x, y, 0, 0)
    >>> U = navigation_function(f, x, y, 0, 0)
    >>> gamma, factors = navigation_parts(f, x, y, 0, 0)
    >>> scale = (gamma**3 + sp.Mul(*factors)) ** sp.Rational(-4, 3) / 3
    >>> pt = {x: sp.Rational(1, 3), y: sp.Rational(-1, 2)}
    >>> [sp.simplify((sp.diff(U, v) - scale * c).subs(pt)) for v, c in zip((x, y), F)]
    [0, 0]
    """
    gamma, factors = navigation_parts(family, x, y, gx, gy)
    bs = sp.symbols(f"beta_0:{len(factors)}", real=True)
    product = sp.Mul(*bs)
    values = {b: (sp.Max(f, 0) if clipped else f) for b, f in zip(bs, factors, strict=True)}
    beta = product.subs(values)
    k = family.kappa
    return [k * beta * sp.diff(gamma, v)
            - gamma * sp.Add(*(sp.diff(product, b).subs(values) * sp.diff(f, v)
                               for b, f in zip(bs, factors, strict=True)))
            for v in (x, y)]


def navigation_gradient_clipped(family: Family, x: sp.Expr, y: sp.Expr, gx: sp.Expr,
                                gy: sp.Expr) -> list[sp.Expr]:
    """grad U of the navigation function by the chain rule, with each sphere factor
    ``beta_i`` entering the outer derivatives as ``max(beta_i, 0)``.

    On the free space (every ``beta_i > 0``) this is exactly ``grad U``; a box that straddles
    an obstacle's circle then gets an enclosure of grad U over its part in the free space,
    instead of the formula continued into the obstacle. Used for interval enclosures only.

    Examples
    --------
    >>> x, y = sp.symbols("x y", real=True)
    >>> f = Family(repulsive="navigation-function", kappa=sp.Integer(2),
    ...            world=((0, 0), sp.Integer(4)), obstacles=(((1, 1), sp.Rational(1, 4)),))
    >>> exact = [sp.diff(navigation_function(f, x, y, 0, 0), v) for v in (x, y)]
    >>> clipped = navigation_gradient_clipped(f, x, y, 0, 0)
    >>> pt = {x: sp.Rational(1, 3), y: sp.Rational(-1, 2)}
    >>> [sp.simplify((a - b).subs(pt)) for a, b in zip(exact, clipped)]
    [0, 0]
    """
    gamma, factors = navigation_parts(family, x, y, gx, gy)
    g = sp.Symbol("gamma_", nonnegative=True)
    bs = sp.symbols(f"beta_0:{len(factors)}", real=True)
    k = family.kappa
    phi = g / (g**k + sp.Mul(*bs)) ** (1 / k)
    clip = {g: gamma, **{b: sp.Max(f, 0) for b, f in zip(bs, factors, strict=True)}}
    outer_g = sp.diff(phi, g).subs(clip)
    outer_b = [sp.diff(phi, b).subs(clip) for b in bs]
    return [outer_g * sp.diff(gamma, v)
            + sp.Add(*(ob * sp.diff(f, v) for ob, f in zip(outer_b, factors, strict=True)))
            for v in (x, y)]
