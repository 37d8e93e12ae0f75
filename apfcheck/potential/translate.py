"""The SymPy tree walk that the CasADi and codac back ends share.

A back end says what a symbol, a number and each node it supports become; the walk, its memo
(a subexpression met twice is translated once) and the folds of sums, products, ``Min`` and
``Max`` are written once, here.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, ClassVar

import sympy as sp

from apfcheck.errors import InvalidArgument

__all__ = ["Translator"]


class Translator:
    """Translate a SymPy expression node by node; subclasses name the target's operations.

    Subclasses set :attr:`target` (for messages), :attr:`unary` (SymPy function class ->
    one-argument target function), :attr:`fmin` and :attr:`fmax`, and implement
    :meth:`number` and :meth:`node` (every other node type; return ``None`` for one the
    target cannot express).  ``cache`` may be shared by several translations that share
    subexpressions.

    Examples
    --------
    >>> class Numbers(Translator):
    ...     target = "float"
    ...     fmin, fmax = staticmethod(min), staticmethod(max)
    ...     def number(self, expr):
    ...         return float(expr)
    ...     def node(self, expr):
    ...         return None
    >>> x, y = sp.symbols("x y")
    >>> Numbers({x: 2.0, y: 5.0})(sp.Max(x * y, y + 1))
    10.0
    >>> Numbers({x: 2.0})(sp.sin(x))
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: cannot translate sin to float: sin(x)
    """

    target: ClassVar[str] = "?"
    unary: ClassVar[Mapping[type, Callable[[Any], Any]]] = {}
    fmin: ClassVar[Callable[[Any, Any], Any]]
    fmax: ClassVar[Callable[[Any, Any], Any]]

    def __init__(self, mapping: Mapping[sp.Symbol, Any], cache: dict | None = None) -> None:
        self.mapping = mapping
        self.cache = {} if cache is None else cache

    def __call__(self, expr: sp.Basic) -> Any:
        if expr in self.cache:
            return self.cache[expr]
        out = self._translate(expr)
        self.cache[expr] = out
        return out

    def _translate(self, expr: sp.Basic) -> Any:
        if isinstance(expr, sp.Symbol):
            if expr not in self.mapping:
                raise InvalidArgument(f"no {self.target} variable for symbol {expr}")
            return self.mapping[expr]
        if expr.is_Number:
            return self.number(expr)
        if isinstance(expr, sp.Add | sp.Mul | sp.Min | sp.Max):
            fold = (_add if isinstance(expr, sp.Add) else _mul if isinstance(expr, sp.Mul)
                    else self.fmin if isinstance(expr, sp.Min) else self.fmax)
            out = self(expr.args[0])
            for a in expr.args[1:]:
                out = fold(out, self(a))
            return out
        if type(expr) in self.unary:
            return self.unary[type(expr)](self(expr.args[0]))
        out = self.node(expr)
        if out is None:
            raise InvalidArgument(f"cannot translate {type(expr).__name__} to {self.target}: "
                                  f"{expr}")
        return out

    def number(self, expr: sp.Number) -> Any:  # pragma: no cover - every back end has one
        raise NotImplementedError

    def node(self, expr: sp.Basic) -> Any:  # pragma: no cover - every back end has one
        raise NotImplementedError


def _add(a: Any, b: Any) -> Any:
    return a + b


def _mul(a: Any, b: Any) -> Any:
    return a * b
