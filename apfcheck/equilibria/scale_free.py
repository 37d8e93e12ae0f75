"""The navigation function's critical points, enclosed on its scale-free polynomial map.

This module owns :class:`NavigationFieldModel`, the interval model the enumeration
(:mod:`apfcheck.equilibria.certify`) uses for ``repulsive = "navigation-function"``, and
:func:`critical_point_model_for`, which picks it. It does no searching.

For ``U = gamma / (gamma^kappa + beta)^(1/kappa)`` (Rimon & Koditschek 1992) the enclosures
of grad U get wider and flatter with every power of kappa: at kappa = 10 the paving settled
nothing of the sphere world in ten minutes. The map ``F = kappa beta grad(gamma) -
gamma grad(beta)`` (:func:`~apfcheck.potential.families.navigation_scale_free_map`, built by
SymPy from the same gamma and beta as U) is a polynomial of degree ``2 M + 3`` for M
obstacles, with kappa only a coefficient, and it carries every fact the enumeration proves:

Proof. Write ``S = gamma^kappa + beta`` and ``c = S^(-1/kappa - 1) / kappa``. Then

    grad U = S^(-1/kappa) grad gamma - (gamma / kappa) S^(-1/kappa - 1) grad S
           = S^(-1/kappa - 1) (S grad gamma - gamma^kappa grad gamma - (gamma / kappa) grad beta)
           = c F,

since ``grad S = kappa gamma^(kappa-1) grad gamma + grad beta`` and ``S - gamma^kappa =
beta``. On the free space every sphere factor is positive, so ``beta > 0``, ``S > 0`` and
``c > 0`` (kappa >= 1), and c is smooth there. Hence:

* zeros: grad U(q) = 0 exactly where F(q) = 0;
* windings: F and grad U are positive multiples of each other at every point of a curve that
  avoids their zeros, so they have the same angle there and the same winding number (the
  completeness check's boundary and body windings are unchanged);
* types: ``Hess U = grad(c F) = c DF + F (grad c)^T``, so at a zero q of F,
  ``Hess U(q) = c(q) DF(q)`` with ``c(q) > 0``. DF(q) is therefore symmetric there, and it has
  the same eigenvalue signs as Hess U(q) (a positive multiple; the ratio is c(q), not 1), hence
  the same type (minimum, saddle, maximum), the same Morse index and the same
  Poincare-Hopf index ``sign det DF(q) = sign det Hess U(q)``; one is singular exactly when the
  other is.

So the Krawczyk test, the exclusion tests and the type classification run unchanged on
``(F, DF)`` instead of ``(grad U, Hess U)``: they prove statements about the zeros of F in a
box, and those are the critical points of U in the box's part of the free space. Reported
values (U, the Hessian eigenvalues) are still those of U itself, from the numpy model.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import sympy as sp

from apfcheck.equilibria._codac import codac, interval_class
from apfcheck.equilibria.intervals import (
    CartesianIntervalModel,
    IntervalModel,
    interval_model_for,
    sympy_to_codac,
)
from apfcheck.potential import PotentialModel
from apfcheck.potential.families import navigation_scale_free_map

__all__ = ["NavigationFieldModel", "critical_point_model_for"]

_NATURAL = codac.EvalMode.NATURAL
# F and DF are polynomials, analytic on the whole plane: codac's centred form (intersected
# with the natural one) is sound for them on any box, and much tighter on small ones.
_CENTRED = codac.EvalMode.DEFAULT


@dataclass(frozen=True, eq=False)
class _NumpyField:
    """F and DF as vectorised numpy functions (for Newton proposals and test directions).

    ``gradient(q, goal)`` returns F with the shape of ``q`` ``(..., 2)``; ``hessian(q, goal)``
    returns DF with shape ``(..., 2, 2)``. Nothing is proved from them.
    """

    _field: object
    _jacobian: object

    def gradient(self, q, goal) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        goal = np.broadcast_to(np.asarray(goal, dtype=float), q.shape)
        parts = self._field(q[..., 0], q[..., 1], goal[..., 0], goal[..., 1])
        return np.stack([np.broadcast_to(np.asarray(p, float), q.shape[:-1]) for p in parts],
                        axis=-1)

    def hessian(self, q, goal) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        goal = np.broadcast_to(np.asarray(goal, dtype=float), q.shape)
        parts = self._jacobian(q[..., 0], q[..., 1], goal[..., 0], goal[..., 1])
        flat = np.stack([np.broadcast_to(np.asarray(p, float), q.shape[:-1]) for p in parts],
                        axis=-1)
        return flat.reshape(*q.shape[:-1], 2, 2)


@interval_class
@dataclass(frozen=True, eq=False)
class NavigationFieldModel(CartesianIntervalModel):
    """Interval enclosures of the navigation function's scale-free map F and its Jacobian.

    ``gradient``, ``directional`` and ``hessian`` (the methods the enumeration calls) enclose
    F, ``d . F`` and DF, not grad U and Hess U: the module docstring proves that F = c grad U
    with c > 0 on the free space, so the zeros, their types and indices, and the windings are
    the same. Away from a zero, DF says nothing about the sign of Hess U: these enclosures are
    for locating zeros and typing them, not for bounds on U's curvature over a box. Use
    :func:`~apfcheck.equilibria.intervals.interval_model_for` for enclosures of grad U itself.

    Examples
    --------
    >>> from apfcheck.scenario import loads_scenario
    >>> s = loads_scenario('name = "nf"\\n[potential]\\nrepulsive = "navigation-function"\\n'
    ...                    'kappa = 10\\n[[trees]]\\ncenter = [0.0, 0.0]\\nradius = 0.2\\n'
    ...                    '[dock]\\ncenter = [0.6, -0.6]\\n[robots]\\ncount = 1\\n'
    ...                    'battery = [90]\\n')
    >>> im = NavigationFieldModel.from_scenario(s)
    >>> from apfcheck.equilibria.certify import krawczyk
    >>> krawczyk(im, ((0.59, 0.61), (-0.61, -0.59)), (0.6, -0.6))[0]
    <Krawczyk.UNIQUE: 'unique'>
    """

    field_notes = ("critical points certified on the scale-free polynomial map "
                   "F = kappa beta grad(gamma) - gamma grad(beta): grad U = "
                   "(gamma^kappa + beta)^(-1/kappa - 1) / kappa F with a positive factor on "
                   "the free space, so F has the same zeros, windings and, by Hess U = c DF "
                   "at a zero (c > 0), the same types and indices",)

    @classmethod
    def from_scenario(cls, scenario, *, parked: Sequence[Sequence[float]] = ()
                      ) -> NavigationFieldModel:
        """Build the enclosures for ``scenario``'s navigation function (robots do not act on
        it, so ``parked`` changes nothing)."""
        model = PotentialModel.from_scenario(scenario, parked=parked)
        if not model.family.replaces_sum:
            raise ValueError("NavigationFieldModel needs repulsive = 'navigation-function'")
        return cls(model, float(model.k_att))

    @cached_property
    def field(self) -> list[sp.Expr]:
        """The SymPy map F (two components), from the model's own gamma and beta."""
        return navigation_scale_free_map(self.model.family, *self.model.symbols)

    @cached_property
    def field_jacobian(self) -> list[sp.Expr]:
        """DF, row by row: ``[dF_x/dx, dF_x/dy, dF_y/dx, dF_y/dy]``."""
        x, y, _, _ = self.model.symbols
        return [sp.diff(c, v) for c in self.field for v in (x, y)]

    @cached_property
    def _gradient_exprs(self) -> list[sp.Expr]:
        # Sphere factors clipped at 0 where they multiply: F over the free part of a box.
        return navigation_scale_free_map(self.model.family, *self.model.symbols, clipped=True)

    @cached_property
    def _smooth_functions(self):
        x, g, d = self._vars
        cache: dict = {}
        fx, fy = (sympy_to_codac(e, self._mapping, cache) for e in self.field)
        return (codac.AnalyticFunction([x, g], codac.vec(fx, fy)),
                codac.AnalyticFunction([x, g, d], d[0] * fx + d[1] * fy))

    @cached_property
    def hessian_function(self) -> codac.AnalyticFunction:
        """``(q, goal) -> DF`` (four components, row by row) as a codac function."""
        return self._position_goal_function(self.field_jacobian)

    def _meets_spheres(self, bounds) -> bool:
        return not self._clear_of_spheres(bounds)

    def gradient(self, bounds, goal) -> codac.IntervalVector:
        """Enclosure of F over the box's part in the free space.

        The polynomial F over the whole box (centred form) contains it; where the box meets
        a sphere, the clipped form does too, and so does their intersection. A degenerate box
        (a point) gets F itself, as the Krawczyk test needs, even inside an obstacle.
        """
        X, G = self.box(bounds), self.point(goal)
        whole = self._smooth_functions[0].eval(_CENTRED, X, G)
        (xlo, xhi), (ylo, yhi) = bounds
        if (xlo == xhi and ylo == yhi) or not self._meets_spheres(bounds):
            return whole
        return whole & self.gradient_function.eval(_NATURAL, X, G)

    def directional(self, bounds, goal, d) -> codac.Interval:
        """Enclosure of ``d . F`` over the box's part in the free space (as :meth:`gradient`)."""
        X, G, D = self.box(bounds), self.point(goal), self.point(d)
        whole = self._smooth_functions[1].eval(_CENTRED, X, G, D)
        if not self._meets_spheres(bounds):
            return whole
        return whole & self.directional_function.eval(_NATURAL, X, G, D)

    def polar_hessian(self, bounds, goal) -> list[list[codac.Interval]]:
        """Enclosure of DF over the whole box (the Jacobian of the polynomial F)."""
        h = self.hessian_function.eval(_CENTRED, self.box(bounds), self.point(goal))
        return [[h[0], h[1]], [h[2], h[3]]]

    @cached_property
    def newton_field(self) -> _NumpyField:
        """F and DF compiled to numpy from the same SymPy expressions."""
        args = list(self.model.symbols)
        return _NumpyField(sp.lambdify(args, self.field, modules="numpy", cse=True),
                           sp.lambdify(args, self.field_jacobian, modules="numpy", cse=True))

    def point_gradient(self, q, goal) -> np.ndarray:
        """Float F at one point (a direction only)."""
        return self.newton_field.gradient(np.asarray(q, dtype=float), goal)

    def direction_hint(self, q, goal) -> tuple[float, float]:
        with np.errstate(all="ignore"):
            g = self.point_gradient(q, goal)
        return float(g[0]), float(g[1])


def critical_point_model_for(scenario, *, parked: Sequence[Sequence[float]] = ()
                             ) -> IntervalModel:
    """The interval model the enumeration certifies on: the navigation function's scale-free
    map (:class:`NavigationFieldModel`), else
    :func:`~apfcheck.equilibria.intervals.interval_model_for` (grad U itself).

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> type(critical_point_model_for(load_scenario("paper"))).__name__
    'IntervalModel'
    """
    if scenario.potential.repulsive == "navigation-function":
        return NavigationFieldModel.from_scenario(scenario, parked=parked)
    return interval_model_for(scenario, parked=parked)

