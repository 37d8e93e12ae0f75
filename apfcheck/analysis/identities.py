"""Symbolic identities between the paper's written formulas and the model's derivatives.

Each check builds the paper's formula as a SymPy expression, takes the matching derivative of
the model (:func:`apfcheck.potential.repulsive_term`), and simplifies the difference branch by
branch. A difference that simplifies to 0 for symbolic parameters is a proof for every
parameter value; one that does not is evaluated at an exact rational point to produce a witness.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from apfcheck.potential.symbolic import repulsive_term

__all__ = [
    "ForceIdentity",
    "GenericRepeller",
    "generic_repeller",
    "inner",
    "reduced_difference",
    "repulsive_force_identity",
]


@dataclass(frozen=True)
class GenericRepeller:
    """Symbols of one repeller at ``(cx, cy)`` with ``offset``, ``rho0`` and ``k_rep``.

    ``r`` is the centre distance, ``rho = r - offset`` the model's distance.
    """

    x: sp.Symbol
    y: sp.Symbol
    cx: sp.Symbol
    cy: sp.Symbol
    offset: sp.Symbol
    rho0: sp.Symbol
    k_rep: sp.Symbol
    r: sp.Expr
    rho: sp.Expr
    term: sp.Piecewise


@cache
def generic_repeller() -> GenericRepeller:
    """A repeller with every parameter symbolic, built from the model's own eq. (2) term."""
    x, y, cx, cy = sp.symbols("x y c_x c_y", real=True)
    offset = sp.Symbol("s", nonnegative=True)
    rho0, k = sp.symbols("rho0 k_rep", positive=True)
    r = sp.sqrt((x - cx) ** 2 + (y - cy) ** 2)
    rho = r - offset
    return GenericRepeller(x, y, cx, cy, offset, rho0, k, r, rho,
                           repulsive_term(rho, k_rep=k, rho0=rho0))


def inner(expr: sp.Expr) -> sp.Expr:
    """The inner (``rho <= rho0``) branch of a Piecewise, or the expression itself."""
    if isinstance(expr, sp.Piecewise):
        return expr.args[0][0]
    return expr


def reduced_difference(expr: sp.Expr) -> sp.Expr:
    """Canonical form of a difference of rational expressions in x, y and the centre distance.

    The centre distance ``r = sqrt((x-cx)^2 + (y-cy)^2)`` is replaced by a positive symbol R
    and the numerator is reduced modulo ``R^2 - (x-cx)^2 - (y-cy)^2``; the result is 0 exactly
    when the difference vanishes identically. This is far faster than ``simplify``.

    Examples
    --------
    >>> g = generic_repeller()
    >>> reduced_difference(g.r**2 - (g.x - g.cx)**2 - (g.y - g.cy)**2)
    0
    """
    g = generic_repeller()
    big_r = sp.Symbol("R", positive=True)
    e = sp.together(expr.subs(g.r, big_r))
    num, den = sp.fraction(e)
    relation = big_r**2 - (g.x - g.cx) ** 2 - (g.y - g.cy) ** 2
    rem = sp.rem(sp.expand(num), relation, big_r)
    if sp.expand(rem) == 0:
        return sp.Integer(0)
    return sp.factor(rem) / sp.factor(den.subs(big_r, g.r))


def _condition(expr: sp.Expr) -> sp.Basic:
    return expr.args[0][1] if isinstance(expr, sp.Piecewise) else sp.true


@dataclass(frozen=True)
class ForceIdentity:
    """``-grad term`` minus a written force, per branch, after simplification.

    ``inner_difference`` holds the x and y differences of the inner branch; the outer branches
    are both zero. ``holds`` is true when both simplify to 0 and both sides switch on the same
    condition.
    """

    written: tuple[sp.Expr, sp.Expr]
    model: tuple[sp.Expr, sp.Expr]
    inner_difference: tuple[sp.Expr, sp.Expr]
    same_condition: bool

    @property
    def holds(self) -> bool:
        return self.same_condition and all(d == 0 for d in self.inner_difference)


def repulsive_force_identity(form: str, *, offset: sp.Expr | None = None) -> ForceIdentity:
    """Compare ``-grad U_rep`` of eq. (2) with the paper's written repulsive force.

    Parameters
    ----------
    form
        ``"eq7"``: ``k_rep (1/rho - 1/rho0) rho^-2 (q - q_j)/rho`` (eq. 7, as written);
        ``"drho"``: ``k_rep (1/rho - 1/rho0) rho^-2 d rho/d q`` (section 1.6).
    offset
        Substitute this value for the distance offset (0 for ``distance="center"``); ``None``
        keeps it symbolic.

    Examples
    --------
    >>> repulsive_force_identity("eq7", offset=0).holds
    True
    >>> repulsive_force_identity("eq7").holds   # a body offset breaks eq. (7)'s unit vector
    False
    >>> repulsive_force_identity("drho").holds
    True
    """
    g = generic_repeller()
    subs = {} if offset is None else {g.offset: sp.sympify(offset)}
    rho, k, rho0 = g.rho.subs(subs), g.k_rep, g.rho0
    term = g.term.subs(subs)
    magnitude = k * (1 / rho - 1 / rho0) / rho**2
    if form == "eq7":
        direction = ((g.x - g.cx) / rho, (g.y - g.cy) / rho)
    elif form == "drho":
        direction = (sp.diff(rho, g.x), sp.diff(rho, g.y))
    else:
        raise ValueError(f"form must be 'eq7' or 'drho', got form={form!r}")
    written = tuple(sp.Piecewise((magnitude * d, rho <= rho0), (0, True)) for d in direction)
    model = (sp.piecewise_fold(-sp.diff(term, g.x)), sp.piecewise_fold(-sp.diff(term, g.y)))
    diffs = tuple(reduced_difference(inner(m) - inner(w))
                  for m, w in zip(model, written, strict=True))
    same = all(_condition(m) == _condition(w) for m, w in zip(model, written, strict=True))
    return ForceIdentity(written, model, diffs, same)  # type: ignore[arg-type]
