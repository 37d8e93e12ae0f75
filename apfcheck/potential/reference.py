"""An independent high-precision implementation of the potential, for re-checking witnesses only.

This module deliberately does *not* use :mod:`apfcheck.potential.symbolic`: it reads the
scenario's fields itself and evaluates eq. (1)-(2) term by term in mpmath, and takes gradients
by mpmath's numerical differentiation. The other potential families are restated here from
their sources (see :mod:`apfcheck.potential.families`), and a user expression is evaluated
from its syntax tree by :func:`apfcheck.expr.evaluate_mpmath`, not through SymPy. A REFUTED
witness computed from the SymPy model is accepted only if this second implementation agrees.
Nothing else should call it.
"""

from __future__ import annotations

from collections.abc import Sequence

import mpmath

from apfcheck.expr import evaluate_mpmath
from apfcheck.scenario.model import Scenario
from apfcheck.scenario.tracing import traced_cache

__all__ = ["reference_gradient", "reference_hessian", "reference_value"]


def _mp(value) -> mpmath.mpf:
    """A number as mpf: exact for rationals (Fraction or SymPy) and for "p/q" strings; a float
    stands for the decimal the scenario file shows, as in the exact model."""
    if isinstance(value, mpmath.mpf):
        return value
    if isinstance(value, str):
        num, _, den = value.partition("/")
        return mpmath.mpf(num) / mpmath.mpf(den) if den else mpmath.mpf(num)
    for num_attr, den_attr in (("numerator", "denominator"), ("p", "q")):
        num, den = getattr(value, num_attr, None), getattr(value, den_attr, None)
        if isinstance(num, int) and isinstance(den, int):
            return mpmath.mpf(num) / mpmath.mpf(den)
    return mpmath.mpf(repr(float(value)))


def _terms(scenario: Scenario, parked: Sequence[Sequence[float]]):
    # The conversions dominate an evaluation, and numerical differentiation evaluates U
    # dozens of times at one precision: convert once per (scenario, parked, precision).
    # traced_cache, not lru_cache: a hit must still record the scenario keys read.
    key = tuple(tuple(float(v) for v in p) for p in parked)
    return _terms_at(scenario, key, mpmath.mp.prec)


@traced_cache(maxsize=64)
def _terms_at(scenario: Scenario, parked: tuple, prec: int) -> tuple:
    return tuple(_terms_gen(scenario, parked))


def _terms_gen(scenario: Scenario, parked: Sequence[Sequence[float]]):
    pot = scenario.potential
    surface = pot.distance == "surface"
    r = _mp(scenario.robots.radius)
    for tree in scenario.trees:
        yield _mp(tree.center[0]), _mp(tree.center[1]), _mp(pot.rho0), (
            _mp(tree.radius) + r if surface else mpmath.mpf(0))
    if pot.fires_repel:
        for rho0 in pot.fire_rho0:
            for fire in scenario.fires:
                yield _mp(fire.center[0]), _mp(fire.center[1]), _mp(rho0), mpmath.mpf(0)
    if pot.robots_repel:
        for p in parked:
            yield _mp(p[0]), _mp(p[1]), _mp(pot.rho0), (2 * r if surface else mpmath.mpf(0))


def reference_value(scenario: Scenario, point: Sequence, goal: Sequence, *,
                    parked: Sequence[Sequence[float]] = (), dps: int = 50) -> mpmath.mpf:
    """U at ``point`` for ``goal``, eq. (1)-(2), in ``dps``-digit arithmetic.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> float(reference_value(load_scenario("paper"), (0.5, 0.5), (0.0, 0.0)))
    0.25
    """
    # Never lower the precision a caller (mpmath.diff) has raised.
    with mpmath.workdps(max(dps, mpmath.mp.dps)):
        x, y = (_mp(v) for v in point)
        gx, gy = (_mp(v) for v in goal)
        pot = scenario.potential
        if pot.repulsive == "navigation-function":
            return _navigation(scenario, x, y, gx, gy)
        k_att, k_rep = _mp(pot.k_att), _mp(pot.k_rep)
        d2 = (x - gx) ** 2 + (y - gy) ** 2
        d = mpmath.sqrt(d2)
        if pot.attractive == "quadratic":
            total = k_att / 2 * d2
        elif pot.attractive == "conic":
            total = k_att * d
        else:
            s = _mp(pot.switch_distance)
            total = k_att / 2 * d2 if d <= s else s * k_att * d - k_att / 2 * s * s
        tree = None
        if pot.repulsive == "expression":
            from apfcheck.expr import parse_expression
            from apfcheck.potential.families import expression_symbols

            tree = parse_expression(pot.expression, key="potential.expression",
                                    variables=expression_symbols()).tree
        for cx, cy, rho0, offset in _terms(scenario, parked):
            rho = mpmath.sqrt((x - cx) ** 2 + (y - cy) ** 2) - offset
            if pot.repulsive == "exponential":
                total += _mp(pot.gain) * mpmath.exp(-rho / _mp(pot.length))
                continue
            if tree is not None:
                total += evaluate_mpmath(tree, {"rho": rho, "rho0": rho0, "k_rep": k_rep,
                                                "d_goal": d})
                continue
            if rho <= 0:
                # At or inside a pole (centre, or body contact in surface mode) U is +infinity.
                return mpmath.inf
            if rho <= rho0:
                term = k_rep / 2 * (1 / rho - 1 / rho0) ** 2
                total += term * d ** _mp(pot.n) if pot.repulsive == "ge-cui" else term
        return +total


def _navigation(scenario: Scenario, x, y, gx, gy) -> mpmath.mpf:
    """Rimon-Koditschek's sphere-world function, restated from the 1992 paper."""
    pot = scenario.potential
    xmin, xmax, ymin, ymax = (_mp(b) for b in scenario.arena.bounds)
    gamma = (x - gx) ** 2 + (y - gy) ** 2
    beta = ((xmax - xmin) ** 2 + (ymax - ymin) ** 2) / 4 - (x - (xmin + xmax) / 2) ** 2 \
        - (y - (ymin + ymax) / 2) ** 2
    extra = _mp(scenario.robots.radius) if pot.distance == "surface" else mpmath.mpf(0)
    for t in scenario.trees:
        r = _mp(t.radius) + extra
        beta *= (x - _mp(t.center[0])) ** 2 + (y - _mp(t.center[1])) ** 2 - r * r
    kappa = _mp(pot.kappa)
    return gamma / mpmath.power(gamma**kappa + beta, 1 / kappa)


def reference_gradient(scenario: Scenario, point: Sequence, goal: Sequence, *,
                       parked: Sequence[Sequence[float]] = (), dps: int = 50
                       ) -> tuple[mpmath.mpf, mpmath.mpf]:
    """grad U by mpmath's numerical differentiation of :func:`reference_value`.

    Accurate to far better than double precision away from the switching circles, where U
    is smooth.
    """
    with mpmath.workdps(dps):
        x0, y0 = (_mp(v) for v in point)

        def u(x, y):
            return reference_value(scenario, (x, y), goal, parked=parked, dps=dps)

        return (mpmath.diff(lambda t: u(t, y0), x0), mpmath.diff(lambda t: u(x0, t), y0))


def reference_hessian(scenario: Scenario, point: Sequence, goal: Sequence, *,
                      parked: Sequence[Sequence[float]] = (), dps: int = 50
                      ) -> list[list[mpmath.mpf]]:
    """Hessian of U by mpmath's numerical differentiation (valid off the switching circles)."""
    with mpmath.workdps(dps):
        x0, y0 = (_mp(v) for v in point)

        def u(x, y):
            return reference_value(scenario, (x, y), goal, parked=parked, dps=dps)

        hxx = mpmath.diff(u, (x0, y0), (2, 0))
        hyy = mpmath.diff(u, (x0, y0), (0, 2))
        hxy = mpmath.diff(u, (x0, y0), (1, 1))
        return [[hxx, hxy], [hxy, hyy]]
