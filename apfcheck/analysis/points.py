"""Exact rational points for witnesses: a chosen distance from one repeller, clear of the rest.

A point ``c + rho * u`` with rational ``rho`` and a Pythagorean unit vector ``u`` (for example
``(3/5, 4/5)``) has a rational distance to ``c``; if no other repeller is within its influence
radius, every quantity of the model there is rational, so a witness can be checked exactly.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import sympy as sp

from apfcheck.potential.symbolic import PotentialModel, exact
from apfcheck.scenario.model import Scenario

__all__ = ["IsolatedPoint", "isolated_points", "pythagorean_directions"]


def pythagorean_directions() -> tuple[tuple[sp.Rational, sp.Rational], ...]:
    """Rational unit vectors from the triples (3,4,5), (5,12,13), (8,15,17), (7,24,25), all signs.

    Examples
    --------
    >>> len(pythagorean_directions())
    36
    """
    out = [(sp.Integer(1), sp.Integer(0)), (sp.Integer(0), sp.Integer(1)),
           (sp.Integer(-1), sp.Integer(0)), (sp.Integer(0), sp.Integer(-1))]
    for a, b, c in ((3, 4, 5), (5, 12, 13), (8, 15, 17), (7, 24, 25)):
        for sx in (1, -1):
            for sy in (1, -1):
                out.append((sp.Rational(sx * a, c), sp.Rational(sy * b, c)))
                out.append((sp.Rational(sx * b, c), sp.Rational(sy * a, c)))
    return tuple(out)


@dataclass(frozen=True)
class IsolatedPoint:
    """``point = center + rho * direction``, where only the terms at ``center`` are active."""

    point: tuple[sp.Rational, sp.Rational]
    center: tuple[sp.Rational, sp.Rational]
    rho: sp.Rational
    direction: tuple[sp.Rational, sp.Rational]
    active: tuple[int, ...]


def _in_free_space(scenario: Scenario, p: tuple[float, float]) -> bool:
    if not scenario.arena.contains(p, margin=scenario.robots.radius):
        return False
    r = scenario.robots.radius
    return all(math.dist(p, t.center) > t.radius + r for t in scenario.trees)


def isolated_points(model: PotentialModel, scenario: Scenario, index: int,
                    rhos: Iterable[sp.Rational],
                    directions: Sequence[tuple[sp.Rational, sp.Rational]] | None = None,
                    *, free: bool = True) -> Iterable[IsolatedPoint]:
    """Yield points at centre distance ``offset + rho`` from repeller ``index``.

    Only the terms centred where repeller ``index`` is (a fire repels once per radius) are
    active there; the point lies in the arena and, when ``free``, outside every tree body
    inflated by the robot radius. Distances are exact rationals.
    """
    rep = model.repellers[index]
    cx, cy = exact(rep.center[0]), exact(rep.center[1])
    same = [k for k, r in enumerate(model.repellers) if r.center == rep.center]
    for rho in rhos:
        for ux, uy in directions or pythagorean_directions():
            dist = rep.exact_offset + rho
            p = (cx + dist * ux, cy + dist * uy)
            pf = (float(p[0]), float(p[1]))
            if free and not _in_free_space(scenario, pf):
                continue
            if not scenario.arena.contains(pf):
                continue
            clear = True
            for k, other in enumerate(model.repellers):
                if k in same:
                    continue
                gap = math.dist(pf, other.center) - other.offset
                if gap <= other.rho0 * (1 + 1e-9):
                    clear = False
                    break
            if clear:
                yield IsolatedPoint(p, (cx, cy), rho, (ux, uy), tuple(same))
