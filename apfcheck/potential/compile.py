"""Compilation of the SymPy potentials to vectorised numpy and to CasADi.

Both back ends are generated from the very expressions of :mod:`apfcheck.potential.symbolic`
(value, gradient and Hessian); nothing here restates a formula. The numpy functions broadcast
over leading axes; the CasADi functions take column vectors and are what IPOPT and automatic
differentiation use.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np
import sympy as sp

from apfcheck.errors import InvalidArgument
from apfcheck.potential.translate import Translator

__all__ = ["NUMPY_MODULES", "CasadiPotential", "NumpyPotential", "sympy_to_casadi",
           "template_gradient_hessian"]


def _dirac_delta(x, *order):
    # DiracDelta is zero off its switching set (measure zero): a pointwise Hessian of a
    # kinked term (SymPy's second derivative of Max or Abs) is its value elsewhere.
    return np.zeros_like(np.asarray(x, dtype=float))


def _select(condlist, choicelist, default=0):
    """``numpy.select`` as nested ``numpy.where``: the same elements, bit for bit.

    A lambdified ``Piecewise`` calls ``select``; numpy's broadcasts every condition and choice
    up front, which costs more than the arithmetic on the small arrays of a gradient flow.

    Examples
    --------
    >>> x = np.array([-1.0, 0.5, 3.0])
    >>> _select([x < 0, x < 1], [-x, 2 * x], default=np.nan).tolist()
    [1.0, 1.0, nan]
    """
    out = np.asarray(default)
    for cond, choice in zip(reversed(condlist), reversed(choicelist), strict=True):
        out = np.where(cond, choice, out)  # the first true condition is applied last
    return out


#: ``modules`` for every numpy lambdify: numpy, plus the distributions SymPy's derivatives of
#: piecewise functions contain (``Heaviside`` and ``sign`` numpy prints itself), and a
#: cheaper ``select`` for ``Piecewise``.
NUMPY_MODULES = [{"DiracDelta": _dirac_delta, "select": _select}, "numpy"]


def _lambdify_components(args: Sequence[sp.Symbol], exprs: Sequence[sp.Expr]) -> Callable:
    # One lambdified function returning a tuple; constant components come back as scalars,
    # so the caller broadcasts them against the inputs.
    return sp.lambdify(list(args), list(exprs), modules=NUMPY_MODULES, cse=True)


@lru_cache(maxsize=32)
def template_gradient_hessian(x: sp.Symbol, y: sp.Symbol, template: sp.Expr
                              ) -> tuple[sp.Matrix, sp.Matrix]:
    """Gradient and Hessian of a parametric template (see
    ``PotentialModel.template_derivatives``), once per template."""
    return (sp.Matrix([sp.diff(template, x), sp.diff(template, y)]),
            sp.hessian(template, (x, y)))


@lru_cache(maxsize=32)
def _compiled(args: tuple, syms: tuple, template: sp.Expr
              ) -> tuple[Callable, Callable, Callable]:
    """Lambdified (value, gradient, Hessian) of a parametric template, once per template."""
    grad, hess = template_gradient_hessian(args[0], args[1], template)
    full = [*args, *syms]
    return (sp.lambdify(full, template, modules=NUMPY_MODULES, cse=True),
            _lambdify_components(full, list(grad)),
            _lambdify_components(full, list(hess)))


def _bind(fn: Callable, consts: tuple[float, ...]) -> Callable:
    def bound(*cols):
        return fn(*cols, *consts)

    return bound


def _broadcast_stack(parts: Sequence, shape: tuple[int, ...]) -> np.ndarray:
    return np.stack([np.broadcast_to(np.asarray(p, dtype=float), shape) for p in parts], axis=-1)


@dataclass(frozen=True, eq=False)
class NumpyPotential:
    """Vectorised value, gradient and Hessian of a potential.

    For a single-robot model, ``q`` and ``goal`` have shape ``(..., 2)`` (broadcast together).
    For a joint model they have shape ``(..., n_robots, 2)``. Outputs: value ``(...)``,
    gradient like ``q``, Hessian ``(..., d, d)`` with ``d = 2`` or ``2 * n_robots``.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> from apfcheck.potential import PotentialModel
    >>> f = PotentialModel.from_scenario(load_scenario("paper")).numpy
    >>> f.gradient(np.array([[0.5, 0.5]]), np.array([0.0, 0.0])).round(6).tolist()
    [[0.5, 0.5]]
    """

    n_robots: int
    _value: Callable
    _gradient: Callable
    _hessian: Callable

    @classmethod
    def from_model(cls, model) -> NumpyPotential:
        """Compile a :class:`~apfcheck.potential.PotentialModel`.

        The model's parametric template (:attr:`~apfcheck.potential.PotentialModel.parametric`:
        gains, centres and radii as arguments) is what gets compiled, once per template, so
        models that differ only in their numbers (a parameter sweep) reuse one compilation;
        the gradient and Hessian are differentiated from the template.
        """
        args = model.symbols
        par = model.parametric
        if par is None:
            return cls(1, sp.lambdify(list(args), model.expr, modules=NUMPY_MODULES, cse=True),
                       _lambdify_components(args, list(model.gradient)),
                       _lambdify_components(args, list(model.hessian)))
        template, syms, values = par
        fns = _compiled(tuple(args), syms, template)
        consts = tuple(float(v) for v in values)
        return cls(1, *(_bind(f, consts) for f in fns))

    @classmethod
    def from_joint(cls, joint) -> NumpyPotential:
        """Compile a :class:`~apfcheck.potential.JointPotentialModel`."""
        args = (*joint.positions, *joint.goals)
        return cls(joint.n_robots, sp.lambdify(list(args), joint.expr, modules=NUMPY_MODULES,
                                               cse=True),
                   _lambdify_components(args, list(joint.gradient)),
                   _lambdify_components(args, list(joint.hessian)))

    def _args(self, q, goal) -> tuple[list[np.ndarray], tuple[int, ...]]:
        q = np.asarray(q, dtype=float)
        goal = np.asarray(goal, dtype=float)
        tail = (2,) if self.n_robots == 1 else (self.n_robots, 2)
        for name, arr in (("q", q), ("goal", goal)):
            if arr.shape[arr.ndim - len(tail):] != tail:
                raise InvalidArgument(f"{name} must have trailing shape {tail}, "
                                      f"got {name}.shape={arr.shape}")
        q, goal = np.broadcast_arrays(q, goal)
        lead = q.shape[: q.ndim - len(tail)]
        flat_q = q.reshape((*lead, -1))
        flat_g = goal.reshape((*lead, -1))
        cols = [flat_q[..., k] for k in range(flat_q.shape[-1])]
        cols += [flat_g[..., k] for k in range(flat_g.shape[-1])]
        return cols, lead

    def value(self, q, goal) -> np.ndarray:
        """Potential at ``q`` for ``goal``; ``inf`` or ``nan`` at a pole."""
        cols, lead = self._args(q, goal)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.broadcast_to(np.asarray(self._value(*cols), dtype=float), lead).copy()

    def gradient(self, q, goal) -> np.ndarray:
        """``grad U`` at ``q``, same shape as ``q``."""
        cols, lead = self._args(q, goal)
        with np.errstate(divide="ignore", invalid="ignore"):
            g = _broadcast_stack(self._gradient(*cols), lead)
        return g if self.n_robots == 1 else g.reshape((*lead, self.n_robots, 2))

    def hessian(self, q, goal) -> np.ndarray:
        """Hessian at ``q``, shape ``(..., d, d)``."""
        cols, lead = self._args(q, goal)
        d = 2 * self.n_robots
        with np.errstate(divide="ignore", invalid="ignore"):
            h = _broadcast_stack(self._hessian(*cols), lead)
        return h.reshape((*lead, d, d))


_RELATIONS = {
    sp.LessThan: lambda a, b: a <= b,
    sp.StrictLessThan: lambda a, b: a < b,
    sp.GreaterThan: lambda a, b: a >= b,
    sp.StrictGreaterThan: lambda a, b: a > b,
}

_FUNCTIONS = {
    sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.exp: ca.exp, sp.log: ca.log,
    sp.Abs: ca.fabs, sp.atan: ca.atan, sp.tanh: ca.tanh,
}


class _Casadi(Translator):
    """The CasADi back end of :class:`~apfcheck.potential.translate.Translator`."""

    target = "CasADi"
    unary = _FUNCTIONS
    fmin, fmax = staticmethod(ca.fmin), staticmethod(ca.fmax)

    def number(self, expr: sp.Number) -> ca.SX:
        return ca.SX(float(expr))

    def node(self, expr: sp.Basic) -> ca.SX | None:
        if expr in (sp.pi, sp.E):
            return ca.SX(float(expr))
        if expr is sp.true or expr is sp.false:
            return ca.SX(1.0 if expr is sp.true else 0.0)
        if isinstance(expr, sp.Pow):
            base, e = expr.args
            if e == sp.Rational(1, 2):
                return ca.sqrt(self(base))
            if e == -1:
                return 1 / self(base)
            if e.is_Integer:
                return ca.power(self(base), int(e))
            return ca.power(self(base), self(e))
        if isinstance(expr, sp.Piecewise):
            out = None
            for value, cond in reversed(expr.args):
                branch = self(value)
                out = branch if (cond is sp.true and out is None) else ca.if_else(
                    self(cond), branch, out if out is not None else ca.SX(float("nan")))
            return out
        if type(expr) in _RELATIONS:
            return _RELATIONS[type(expr)](self(expr.lhs), self(expr.rhs))
        if isinstance(expr, sp.And | sp.Or):
            fold = ca.logic_and if isinstance(expr, sp.And) else ca.logic_or
            out = self(expr.args[0])
            for a in expr.args[1:]:
                out = fold(out, self(a))
            return out
        if isinstance(expr, sp.Not):
            return ca.logic_not(self(expr.args[0]))
        if isinstance(expr, sp.atan2):
            return ca.atan2(self(expr.args[0]), self(expr.args[1]))
        if isinstance(expr, sp.Heaviside):
            s = self(expr.args[0])
            at_zero = float(expr.args[1]) if len(expr.args) > 1 else 0.5
            return ca.if_else(s > 0, 1.0, ca.if_else(s < 0, 0.0, at_zero))
        if isinstance(expr, sp.sign):
            return ca.sign(self(expr.args[0]))
        if isinstance(expr, sp.DiracDelta):
            return ca.SX(0.0)  # zero off its switching set, a set of measure zero
        return None


def sympy_to_casadi(expr: sp.Basic, mapping: dict[sp.Symbol, ca.SX],
                    _cache: dict | None = None) -> ca.SX:
    """Translate a SymPy expression tree node by node into CasADi SX.

    Supports the operations the APF models use: sums, products, powers, square roots,
    ``Piecewise`` (as nested ``if_else``), comparisons, ``And``/``Or``, elementary functions,
    and the ``Heaviside``, ``sign`` and ``DiracDelta`` of SymPy's derivatives of kinks
    (``DiracDelta`` as 0, its value off a set of measure zero).

    Examples
    --------
    >>> x = sp.Symbol("x")
    >>> X = ca.SX.sym("x")
    >>> f = ca.Function("f", [X], [sympy_to_casadi(sp.Piecewise((1/x, x <= 2), (0, True)),
    ...                                            {x: X})])
    >>> float(f(1.0)), float(f(4.0))
    (1.0, 0.0)
    """
    return _Casadi(mapping, _cache)(expr)


@dataclass(frozen=True, eq=False)
class CasadiPotential:
    """CasADi functions ``U(q, g)``, ``grad(q, g)`` and ``hess(q, g)`` of one potential.

    ``q`` and ``g`` are column vectors of length ``d = 2 * n_robots`` (robot-major:
    ``x0, y0, x1, y1, ...``). :meth:`value`, :meth:`gradient` and :meth:`hessian` evaluate many
    points at once with ``Function.map``.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> from apfcheck.potential import PotentialModel
    >>> c = PotentialModel.from_scenario(load_scenario("paper")).casadi
    >>> float(c.value_fn([0.5, 0.5], [0.0, 0.0]))
    0.25
    """

    n_robots: int
    value_fn: ca.Function
    gradient_fn: ca.Function
    hessian_fn: ca.Function

    @classmethod
    def _build(cls, n_robots: int, qsyms, gsyms, expr, gradient, hessian) -> CasadiPotential:
        d = 2 * n_robots
        q = ca.SX.sym("q", d)
        g = ca.SX.sym("g", d)
        mapping = {s: q[k] for k, s in enumerate(qsyms)}
        mapping.update({s: g[k] for k, s in enumerate(gsyms)})
        cache: dict = {}
        value = sympy_to_casadi(expr, mapping, cache)
        grad = ca.vertcat(*[sympy_to_casadi(e, mapping, cache) for e in gradient])
        hess = ca.reshape(ca.vertcat(*[sympy_to_casadi(e, mapping, cache) for e in hessian]),
                          d, d).T
        return cls(n_robots, ca.Function("U", [q, g], [value], ["q", "g"], ["U"]),
                   ca.Function("gradU", [q, g], [grad], ["q", "g"], ["gradU"]),
                   ca.Function("hessU", [q, g], [hess], ["q", "g"], ["hessU"]))

    @classmethod
    def from_model(cls, model) -> CasadiPotential:
        """Compile a :class:`~apfcheck.potential.PotentialModel`."""
        x, y, gx, gy = model.symbols
        return cls._build(1, (x, y), (gx, gy), model.expr, list(model.gradient),
                          list(model.hessian))

    @classmethod
    def from_joint(cls, joint) -> CasadiPotential:
        """Compile a :class:`~apfcheck.potential.JointPotentialModel`."""
        return cls._build(joint.n_robots, joint.positions, joint.goals, joint.expr,
                          list(joint.gradient), list(joint.hessian))

    def _columns(self, q, goal) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
        d = 2 * self.n_robots
        q = np.asarray(q, dtype=float)
        goal = np.asarray(goal, dtype=float)
        q, goal = np.broadcast_arrays(q.reshape((*q.shape[: q.ndim - (1 if self.n_robots == 1
                                                                       else 2)], d)),
                                      goal.reshape((*goal.shape[: goal.ndim - (
                                          1 if self.n_robots == 1 else 2)], d)))
        lead = q.shape[:-1]
        return q.reshape(-1, d).T, goal.reshape(-1, d).T, lead

    def value(self, q, goal) -> np.ndarray:
        """Batched value, same conventions as :meth:`NumpyPotential.value`."""
        Q, G, lead = self._columns(q, goal)
        out = np.asarray(self.value_fn.map(Q.shape[1])(Q, G)).reshape(-1)
        return out.reshape(lead)

    def gradient(self, q, goal) -> np.ndarray:
        """Batched gradient, same shape as ``q``."""
        Q, G, lead = self._columns(q, goal)
        out = np.asarray(self.gradient_fn.map(Q.shape[1])(Q, G)).T
        shape = (*lead, 2) if self.n_robots == 1 else (*lead, self.n_robots, 2)
        return out.reshape(shape)

    def hessian(self, q, goal) -> np.ndarray:
        """Batched Hessian, shape ``(..., d, d)``."""
        Q, G, lead = self._columns(q, goal)
        d = 2 * self.n_robots
        out = np.asarray(self.hessian_fn.map(Q.shape[1])(Q, G))  # (d, d * n)
        return out.reshape(d, -1, d).transpose(1, 0, 2).reshape((*lead, d, d))
