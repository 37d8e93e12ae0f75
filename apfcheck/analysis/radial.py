"""Exact facts about the radial profile of eq. (2), phi(rho) = k/2 (1/rho - 1/rho0)^2.

Every repulsive term of the model is ``phi(rho(q))`` with ``rho = ||q - c|| - offset``, so bounds
on the gradient and Hessian of a term reduce to bounds on ``phi'`` and ``phi''`` over an interval
of rho. The bounds here are derived with SymPy from :func:`apfcheck.potential.repulsive_term`
itself and proved monotone symbolically before they are used.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from apfcheck.potential.symbolic import repulsive_term

__all__ = [
    "RadialProfile",
    "TermBound",
    "monotonicity_certificate",
    "radial_profile",
    "term_bounds",
]


@dataclass(frozen=True)
class RadialProfile:
    """``phi`` inside the influence radius and its first two derivatives in ``rho``."""

    rho: sp.Symbol
    k_rep: sp.Symbol
    rho0: sp.Symbol
    phi: sp.Expr
    dphi: sp.Expr
    d2phi: sp.Expr


@cache
def radial_profile() -> RadialProfile:
    """The inner branch of eq. (2) with symbolic ``k_rep, rho0 > 0`` and its derivatives.

    Examples
    --------
    >>> p = radial_profile()
    >>> sp.simplify(p.d2phi - p.k_rep * (3 * p.rho0 - 2 * p.rho) / (p.rho**4 * p.rho0))
    0
    """
    rho, k, rho0 = sp.symbols("rho k_rep rho0", positive=True)
    inner = repulsive_term(rho, k_rep=k, rho0=rho0).args[0][0]
    d1 = sp.simplify(sp.diff(inner, rho))
    d2 = sp.simplify(sp.diff(inner, rho, 2))
    return RadialProfile(rho, k, rho0, inner, d1, d2)


@dataclass(frozen=True)
class TermBound:
    """Certified bounds for one repulsive term on ``{rho >= delta}``.

    ``grad_bound`` bounds ``||grad term||``; ``hessian_bound`` bounds the spectral norm of its
    Hessian on ``{rho >= delta}``; ``lipschitz`` bounds the Lipschitz constant of its gradient
    between any two points of ``{rho >= delta}``, even when the segment joining them crosses the
    excluded disc. All are exact SymPy numbers.
    """

    delta: sp.Expr
    grad_bound: sp.Expr
    hessian_bound: sp.Expr
    lipschitz: sp.Expr


def _monotone_decreasing_proof() -> dict[str, str]:
    """Prove -phi' >= 0, phi'' > 0, and both decreasing on (0, rho0]; return the derivations.

    With rho = rho0 * s, each expression is (positive monomial) * (linear polynomial in s) over
    a positive denominator, so its sign on 0 < s < 1 is read off the polynomial's end values.
    """
    p = radial_profile()
    rho, rho0 = p.rho, p.rho0
    s = sp.Symbol("s", positive=True)
    exprs = {
        "-phi'": (-p.dphi, 1),
        "phi''": (p.d2phi, 1),
        "d(-phi')/drho": (sp.diff(-p.dphi, rho), -1),
        "d(phi'')/drho": (sp.diff(p.d2phi, rho), -1),
    }
    out = {}
    for name, (expr, want) in exprs.items():
        scaled = sp.factor(expr.subs(rho, rho0 * s))
        num, den = sp.fraction(scaled)
        if not den.is_positive or _sign_on_unit_interval(num, s) != want:
            raise AssertionError(f"radial monotonicity proof failed for {name}: {scaled}")
        out[name] = f"{scaled}  (sign {'+' if want > 0 else '-'} on 0 < rho < rho0)"
    return out


def _sign_on_unit_interval(numerator: sp.Expr, s: sp.Symbol) -> int:
    """Sign of ``numerator`` on 0 < s < 1 when it is linear in s (other symbols positive)."""
    poly = sp.Poly(sp.expand(numerator), s)
    if poly.degree() > 1:
        return 0
    ends = [sp.simplify(numerator.subs(s, v)) for v in (0, 1)]
    for want in (1, -1):
        # Linear in s: a sign kept (or zero) at both ends, and not zero at both, holds inside.
        if all((want * e).is_nonnegative for e in ends) and not all(e.is_zero for e in ends):
            return want
    return 0


@cache
def monotonicity_certificate() -> dict[str, str]:
    """The scaled expressions whose signs prove the radial bounds (cached)."""
    return _monotone_decreasing_proof()


def term_bounds(*, k_rep: sp.Expr, rho0: sp.Expr, offset: sp.Expr, delta: sp.Expr) -> TermBound:
    """Bounds for ``phi(||q - c|| - offset)`` on ``{rho >= delta}`` with ``0 < delta``.

    The Hessian of ``phi(rho(q))`` has eigenvalues ``phi''(rho)`` (radial) and
    ``phi'(rho) / (rho + offset)`` (tangential); both magnitudes decrease in rho on
    ``(0, rho0]`` (proved by :func:`monotonicity_certificate`) and vanish beyond rho0, so their
    supremum over ``rho >= delta`` sits at ``rho = delta``. For the Lipschitz constant between
    points whose joining segment enters ``{rho < delta}``, put ``r1 = offset + delta/2``: either
    the segment keeps centre distance ``>= r1`` (then the Hessian bound at ``rho = delta/2``
    applies along it), or its length is at least ``2 sqrt(R^2 - r1^2)`` with
    ``R = offset + delta`` and the gradient difference is at most ``2 * grad_bound``.

    Examples
    --------
    >>> b = term_bounds(k_rep=sp.Rational(3, 10), rho0=sp.Rational(1, 5), offset=0,
    ...                 delta=sp.Rational(21, 200))
    >>> round(float(b.grad_bound), 3), round(float(b.hessian_bound), 1)
    (123.097, 4812.8)
    """
    monotonicity_certificate()
    p = radial_profile()
    delta = sp.sympify(delta)
    offset = sp.sympify(offset)
    if delta <= 0:
        raise ValueError(f"delta must be positive, got delta={delta}")
    if delta >= rho0:
        zero = sp.Integer(0)
        return TermBound(delta, zero, zero, zero)
    subs = {p.k_rep: k_rep, p.rho0: rho0}

    def at(expr: sp.Expr, rho_value: sp.Expr) -> sp.Expr:
        return sp.radsimp(expr.subs(subs).subs(p.rho, rho_value))

    grad = at(-p.dphi, delta)
    hess = sp.Max(at(p.d2phi, delta), at(-p.dphi, delta) / (delta + offset))
    half = delta / 2
    hess_half = sp.Max(at(p.d2phi, half), at(-p.dphi, half) / (half + offset))
    big_r, r1 = offset + delta, offset + half
    chord = 2 * sp.sqrt(big_r**2 - r1**2)
    lipschitz = sp.Max(hess_half, 2 * grad / chord)
    return TermBound(delta, grad, hess, lipschitz)
