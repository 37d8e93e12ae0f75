"""Safe user expressions: a small grammar of our own, parsed straight into SymPy.

A scenario may hold formulas (``[potential] expression = "..."``, ``[[lyapunov]] expression``).
They never reach ``eval``, ``exec`` or ``sympify``: a tokenizer and a recursive-descent parser
accept only

* numbers (``2``, ``0.25``, ``1e-3``; each becomes the exact rational its decimal shows),
* the variables the caller names,
* ``+ - * / ^`` (``^`` is the power, right-associative, binding tighter than a unary minus),
  parentheses,
* the functions ``exp log sqrt sin cos tanh abs`` (one argument), ``min max`` (two or more) and
  ``piecewise(v1, c1, v2, c2, ..., otherwise)`` whose conditions compare two expressions with
  ``< <= > >=``.

Length, nesting depth, number size and constant powers are bounded, so no input can make the
parser or SymPy run away. So is what a formula costs later (its derivatives are compiled to
numba, numpy, CasADi and codac): every exact constant, in the formula and in its first
derivatives, has numerator and denominator below ``10**18`` (the simulator compiles them as
64-bit integers); a ``min``/``max`` has at most :data:`MAX_MINMAX_OPERANDS` operands (nested
calls merge, as in SymPy) and a formula at most :data:`MAX_SWITCHES` switches; towers of
``exp`` and variable powers are at most :data:`MAX_TOWER` high; and the estimated size of the
second derivatives is at most :data:`MAX_WORK`. The imaginary unit (``sqrt(-1)``, ``sqrt(-rho)``
for a positive ``rho``, ``log(-2)``) is refused outright.

Any other input raises :class:`~apfcheck.errors.InvalidScenario` naming the key, the column
(1-based) and the token. The parser also returns its syntax tree, so :func:`evaluate_mpmath`
can evaluate the same formula without SymPy, for independent re-checks, and
:func:`check_real` can sample it on arrays (the scenario loader checks that a formula is real
and finite on the free space with it).

:func:`piecewise_form` rewrites ``min``, ``max`` and ``abs`` as ``Piecewise``, so derivatives
are piecewise derivatives (no ``Heaviside`` or ``DiracDelta``) and the switching sets are
visible to the C^1 proof of :mod:`apfcheck.equilibria.intervals`.

This module owns the grammar only; which variables a key may use, and the domain a formula
must be real on, are its caller's business.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
import sympy as sp
from sympy.functions.elementary.piecewise import ExprCondPair

from apfcheck.errors import InvalidScenario

__all__ = [
    "FUNCTIONS",
    "MAX_CONSTANT",
    "MAX_DEPTH",
    "MAX_LENGTH",
    "MAX_MINMAX_OPERANDS",
    "MAX_SWITCHES",
    "MAX_TOWER",
    "MAX_WORK",
    "ParsedExpression",
    "check_real",
    "evaluate_mpmath",
    "evaluate_numpy",
    "parse_expression",
    "piecewise_form",
]

MAX_LENGTH = 2000
MAX_DEPTH = 40
#: Exclusive bound on every exact constant's numerator and denominator: the simulator prints
#: them into numba code as 64-bit integers (2^63 is about 9.2e18).
MAX_CONSTANT = 10**18
#: Operands of one min or max, nested calls of the same function merged (SymPy merges them,
#: comparing every pair).
MAX_MINMAX_OPERANDS = 8
#: Switches of a whole formula: k - 1 per min/max of k operands, 1 per abs, 1 per piecewise
#: condition.
MAX_SWITCHES = 16
#: Nesting of exp and of powers with a variable exponent (rho^rho^rho is 2 high).
MAX_TOWER = 3
#: Bound on the estimated tree size of a formula's second derivative (see _work).
MAX_WORK = 5_000
_MAX_NUMBER_CHARS = 40
_MAX_DECIMAL_EXPONENT = 300
_MAX_CONSTANT_POWER_DIGITS = 600
_MAX_EXPONENT = 64
# exp of a constant beyond this overflows a float, and SymPy folds exp(n*log(c)) to c^n.
_MAX_EXP_ARGUMENT = 700

# name -> (min args, max args or None for unbounded)
FUNCTIONS: dict[str, tuple[int, int | None]] = {
    "exp": (1, 1), "log": (1, 1), "sqrt": (1, 1), "sin": (1, 1), "cos": (1, 1),
    "tanh": (1, 1), "abs": (1, 1), "min": (2, None), "max": (2, None), "piecewise": (3, None),
}
_UNARY_SYMPY = {"exp": sp.exp, "log": sp.log, "sqrt": sp.sqrt, "sin": sp.sin, "cos": sp.cos,
                "tanh": sp.tanh, "abs": sp.Abs}
_RELATIONS = ("<=", ">=", "<", ">")
_SINGLE = "+-*/^(),"


@dataclass(frozen=True)
class _Token:
    kind: str  # "num", "name", "op", "rel", "end"
    text: str
    column: int


@dataclass(frozen=True)
class ParsedExpression:
    """A parsed formula: its source, its syntax tree and the SymPy expression.

    ``tree`` is nested tuples: ``("num", text)``, ``("var", name)``, ``("neg", a)``,
    ``(op, a, b, column)`` for ``op`` in ``+ - * / ^``, ``("call", name, args, column)`` and
    ``("rel", op, a, b, column)`` (only inside ``piecewise``).
    """

    source: str
    tree: tuple
    expr: sp.Expr

    @property
    def variables(self) -> frozenset[str]:
        """Names of the variables the formula uses."""
        return frozenset(str(s) for s in self.expr.free_symbols)

    @cached_property
    def lowered(self) -> sp.Expr:
        """:attr:`expr` with ``min``, ``max`` and ``abs`` as ``Piecewise`` (see
        :func:`piecewise_form`): the form every model differentiates and compiles."""
        return piecewise_form(self.expr)


def _fail(key: str, column: int, token: str, why: str) -> InvalidScenario:
    shown = repr(token if len(token) <= 20 else token[:17] + "...")
    return InvalidScenario(key, f"column {column}: {why} at token {shown}")


def _tokenize(text: str, key: str) -> list[_Token]:
    out: list[_Token] = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        col = i + 1
        if c in " \t":
            i += 1
            continue
        if c.isascii() and (c.isdigit() or (c == "." and i + 1 < n and text[i + 1].isdigit())):
            j = i
            while j < n and text[j].isascii() and text[j].isdigit():
                j += 1
            if j < n and text[j] == ".":
                j += 1
                while j < n and text[j].isascii() and text[j].isdigit():
                    j += 1
            if j < n and text[j] in "eE":
                k = j + 1
                if k < n and text[k] in "+-":
                    k += 1
                if k < n and text[k].isascii() and text[k].isdigit():
                    j = k
                    while j < n and text[j].isascii() and text[j].isdigit():
                        j += 1
            word = text[i:j]
            if len(word) > _MAX_NUMBER_CHARS:
                raise _fail(key, col, word, f"number longer than {_MAX_NUMBER_CHARS} characters")
            _, _, expo = word.lower().partition("e")
            if expo and abs(int(expo)) > _MAX_DECIMAL_EXPONENT:
                raise _fail(key, col, word,
                            f"decimal exponent beyond +-{_MAX_DECIMAL_EXPONENT}")
            value = sp.Rational(word)
            if abs(value.p) >= MAX_CONSTANT or value.q >= MAX_CONSTANT:
                raise _fail(key, col, word, f"number {_RANGE}")
            out.append(_Token("num", word, col))
            i = j
            continue
        if c.isascii() and (c.isalpha() or c == "_"):
            j = i
            while j < n and text[j].isascii() and (text[j].isalnum() or text[j] == "_"):
                j += 1
            out.append(_Token("name", text[i:j], col))
            i = j
            continue
        two = text[i:i + 2]
        if two in ("<=", ">="):
            out.append(_Token("rel", two, col))
            i += 2
            continue
        if two == "**":
            out.append(_Token("bad", two, col))
            break
        if c in "<>":
            out.append(_Token("rel", c, col))
            i += 1
            continue
        if c in _SINGLE:
            out.append(_Token("op", c, col))
            i += 1
            continue
        shown = c if c.isprintable() else f"U+{ord(c):04X}"
        # Reported when the parser reaches it, so an earlier problem is named first.
        out.append(_Token("bad", shown, col))
        break
    out.append(_Token("end", "", n + 1))
    return out


class _Parser:
    def __init__(self, tokens: list[_Token], key: str, variables: frozenset[str]) -> None:
        self.tokens = tokens
        self.pos = 0
        self.key = key
        self.variables = variables
        self.depth = 0

    @property
    def tok(self) -> _Token:
        return self.tokens[self.pos]

    def error(self, why: str, tok: _Token | None = None) -> InvalidScenario:
        tok = tok or self.tok
        if tok.kind == "bad":
            why = ("unknown operator (write powers with ^)" if tok.text == "**"
                   else "character not allowed in an expression")
        return _fail(self.key, tok.column, tok.text or "end of expression", why)

    def eat(self, text: str) -> _Token:
        tok = self.tok
        if tok.text != text or tok.kind not in ("op", "rel"):
            raise self.error(f"expected {text!r}")
        self.pos += 1
        return tok

    def enter(self) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise self.error(f"expression nested deeper than {MAX_DEPTH} levels")

    def parse(self) -> tuple:
        node = self.expr()
        if self.tok.kind != "end":
            raise self.error("unexpected token")
        return node

    def expr(self) -> tuple:
        self.enter()
        node = self.term()
        while self.tok.kind == "op" and self.tok.text in "+-":
            op, col = self.tok.text, self.tok.column
            self.pos += 1
            node = (op, node, self.term(), col)
        self.depth -= 1
        return node

    def term(self) -> tuple:
        node = self.unary()
        while self.tok.kind == "op" and self.tok.text in "*/":
            op, col = self.tok.text, self.tok.column
            self.pos += 1
            node = (op, node, self.unary(), col)
        return node

    def unary(self) -> tuple:
        if self.tok.kind == "op" and self.tok.text in "+-":
            op = self.tok.text
            self.pos += 1
            self.enter()
            inner = self.unary()
            self.depth -= 1
            return ("neg", inner) if op == "-" else inner
        return self.power()

    def power(self) -> tuple:
        base = self.atom()
        if self.tok.kind == "op" and self.tok.text == "^":
            col = self.tok.column
            self.pos += 1
            self.enter()
            exponent = self.unary()
            self.depth -= 1
            return ("^", base, exponent, col)
        return base

    def atom(self) -> tuple:
        tok = self.tok
        if tok.kind == "num":
            self.pos += 1
            return ("num", tok.text)
        if tok.kind == "name":
            self.pos += 1
            if self.tok.kind == "op" and self.tok.text == "(":
                return self.call(tok)
            if tok.text in FUNCTIONS:
                raise self.error(f"function {tok.text!r} needs parentheses", tok)
            if tok.text not in self.variables:
                allowed = ", ".join(sorted(self.variables)) or "none"
                raise self.error(f"unknown name (variables here: {allowed})", tok)
            return ("var", tok.text)
        if tok.kind == "op" and tok.text == "(":
            self.pos += 1
            node = self.expr()
            self.eat(")")
            return node
        raise self.error("unexpected token")

    def call(self, name: _Token) -> tuple:
        if name.text not in FUNCTIONS:
            raise self.error(f"unknown function (allowed: {', '.join(FUNCTIONS)})", name)
        self.eat("(")
        self.enter()
        args: list[tuple] = []
        while True:
            position = len(args)
            is_condition = name.text == "piecewise" and position % 2 == 1
            args.append(self.condition() if is_condition else self.expr())
            if self.tok.kind == "op" and self.tok.text == ",":
                self.pos += 1
                continue
            break
        close = self.tok
        self.eat(")")
        self.depth -= 1
        lo, hi = FUNCTIONS[name.text]
        if len(args) < lo or (hi is not None and len(args) > hi):
            want = f"{lo}" if hi == lo else f"at least {lo}"
            raise self.error(f"{name.text} takes {want} argument(s), got {len(args)}", close)
        if name.text == "piecewise" and len(args) % 2 == 0:
            raise self.error("piecewise takes value, condition pairs and a final "
                             "otherwise value (an odd number of arguments)", close)
        return ("call", name.text, tuple(args), name.column)

    def condition(self) -> tuple:
        left = self.expr()
        tok = self.tok
        if tok.kind != "rel":
            raise self.error("expected a comparison (< <= > >=) in a piecewise condition")
        self.pos += 1
        return ("rel", tok.text, left, self.expr(), tok.column)


_RANGE = ("out of range (exact constants need numerator and denominator below 1e18: the "
          "simulator compiles them as 64-bit integers)")


def _magnitude(n: int) -> str:
    # str() of an int over 4300 digits raises ValueError (and float() over 1e308 overflows):
    # show big ones rounded, from the bit length if need be.
    if abs(n) < MAX_CONSTANT:
        return str(n)
    if abs(n).bit_length() < 1000:
        return f"{float(n):.3g}"
    return f"~1e{int(abs(n).bit_length() * math.log10(2))}"


def _show_constant(value: sp.Rational) -> str:
    if value.q == 1:
        return _magnitude(value.p)
    return f"{_magnitude(value.p)}/{_magnitude(value.q)}"


def _constant_power_digits(base: sp.Expr, exponent: sp.Expr) -> float:
    # Decimal digits of base**exponent when both are numbers, before SymPy evaluates it.
    try:
        b = abs(float(base))
        e = float(exponent)
    except (TypeError, OverflowError):
        return math.inf
    if b == 0.0 or b == 1.0:
        return 0.0
    return abs(e * math.log10(b)) if math.isfinite(b) else math.inf


class _Builder:
    """Builds the SymPy expression node by node, checking each new node as it appears.

    Every node SymPy returns is scanned once (``seen`` is shared), so the checks cost about
    one pass over the expression: a constant is refused as soon as an operation folds it
    beyond :data:`MAX_CONSTANT`, before the next operation can grow it further.
    """

    def __init__(self, symbols: Mapping[str, sp.Symbol], key: str) -> None:
        self.symbols = symbols
        self.key = key
        self.seen: set[sp.Basic] = set()
        self.switches = 0

    def scan(self, expr: sp.Basic, column: int, token: str) -> sp.Basic:
        stack = [expr]
        while stack:
            e = stack.pop()
            if e in self.seen:
                continue
            self.seen.add(e)
            if e is sp.I:
                raise _fail(self.key, column, token, "complex value (the imaginary unit: a "
                            "square root, log or power of a negative number)")
            if e.is_Rational:
                if abs(e.p) >= MAX_CONSTANT or e.q >= MAX_CONSTANT:
                    raise _fail(self.key, column, token,
                            f"constant {_show_constant(e)} {_RANGE}")
                continue
            if (e.is_Pow and e.base.is_Number and e.base.is_negative
                    and e.exp.is_Number and not e.exp.is_integer):
                raise _fail(self.key, column, token,
                            "complex value (a root of a negative number)")
            stack.extend(e.args)
        return expr

    def switch(self, count: int, column: int, token: str) -> None:
        self.switches += count
        if self.switches > MAX_SWITCHES:
            raise _fail(self.key, column, token,
                        f"more than {MAX_SWITCHES} switches in one expression (k - 1 per "
                        "min/max of k operands, 1 per abs, 1 per piecewise condition)")

    def build(self, node: tuple):
        kind = node[0]
        key = self.key
        if kind == "num":
            return sp.Rational(node[1])
        if kind == "var":
            return self.symbols[node[1]]
        if kind == "neg":
            return -self.build(node[1])
        if kind in "+-*/^":
            a = self.build(node[1])
            b = self.build(node[2])
            col = node[3]
            if kind == "+":
                out = a + b
            elif kind == "-":
                out = a - b
            elif kind == "*":
                out = a * b
            elif kind == "/":
                if b == 0:
                    raise _fail(key, col, "/", "division by zero")
                out = a / b
            else:
                if b.is_Number and abs(b) > _MAX_EXPONENT:
                    raise _fail(key, col, "^", f"constant exponent beyond +-{_MAX_EXPONENT}")
                if a.is_Number and b.is_Number and _constant_power_digits(a, b) > \
                        _MAX_CONSTANT_POWER_DIGITS:
                    raise _fail(key, col, "^", "constant power too large")
                if a == 0 and b.is_Number and b < 0:
                    raise _fail(key, col, "^", "division by zero")
                out = a ** b
            return self.scan(out, col, kind)
        if kind == "call":
            name, args, col = node[1], node[2], node[3]
            if name == "piecewise":
                self.switch(len(args) // 2, col, name)
                pairs = []
                for k in range(0, len(args) - 1, 2):
                    pairs.append((self.build(args[k]), self.build(args[k + 1])))
                pairs.append((self.build(args[-1]), sp.true))
                return self.scan(sp.Piecewise(*pairs), col, name)
            values = [self.build(a) for a in args]
            if name in ("min", "max"):
                cls = sp.Min if name == "min" else sp.Max
                # SymPy merges nested calls and compares every pair of operands: count first.
                merged = sum(len(v.args) if isinstance(v, cls) else 1 for v in values)
                if merged > MAX_MINMAX_OPERANDS:
                    raise _fail(key, col, name, f"{name} of more than {MAX_MINMAX_OPERANDS} "
                                f"operands (nested {name} calls merge), got {merged}")
                self.switch(len(values) - 1, col, name)
                return self.scan(cls(*values), col, name)
            arg = values[0]
            if name == "abs":
                self.switch(1, col, name)
            if name == "exp" and arg.is_number:
                try:
                    big = abs(float(arg)) > _MAX_EXP_ARGUMENT
                except (TypeError, OverflowError):
                    big = True
                if big:
                    raise _fail(key, col, name,
                                f"exp of a constant beyond +-{_MAX_EXP_ARGUMENT}")
            return self.scan(_UNARY_SYMPY[name](arg), col, name)
        if kind == "rel":
            op, a, b, column = node[1], node[2], node[3], node[4]
            left = self.build(a)
            right = self.build(b)
            if left.has(sp.Piecewise) or right.has(sp.Piecewise):
                # SymPy rewrites such a condition by solving inequalities, at every
                # construction of the Piecewise (parse, substitution, each derivative).
                raise _fail(key, column, op,
                            "piecewise inside a piecewise condition (write the cases out)")
            return {"<": sp.Lt, "<=": sp.Le, ">": sp.Gt, ">=": sp.Ge}[op](left, right)
        raise AssertionError(f"unknown node {kind!r}")  # pragma: no cover - grammar is closed


def _tower_height(expr: sp.Basic) -> int:
    """Nesting of exp and of powers whose exponent is not constant, along any path."""
    memo: dict[sp.Basic, int] = {}

    def height(e: sp.Basic) -> int:
        if e in memo:
            return memo[e]
        inner = max((height(a) for a in e.args), default=0)
        tall = isinstance(e, sp.exp) or (e.is_Pow and not e.exp.is_number)
        memo[e] = out = inner + 1 if tall else inner
        return out

    return height(expr)


_CAP = 10**12


def _work(expr: sp.Basic) -> int:
    """Estimated tree size of the second derivative of ``expr`` in any one variable.

    Bottom-up on the DAG: each node gets (size, size of d/dv, size of d2/dv2) from the
    product and chain rules without differentiating anything, so the estimate costs one pass.
    A product of k varying factors costs about k^2 copies of itself at second order, a
    function about a few copies of its argument per order, a ``Piecewise`` its branches'
    derivatives plus its conditions once. Sizes saturate at 10^12. Calibrated on the paper's
    geometry: the limit :data:`MAX_WORK` is about 10 s of symbolic work (Hessian, numpy and
    codac compilation) before ``equilibria`` starts.
    """
    memo: dict[sp.Basic, tuple[int, int, int]] = {}

    def est(e: sp.Basic) -> tuple[int, int, int]:
        if e in memo:
            return memo[e]
        if not e.args:
            out = (1, 1, 1) if isinstance(e, sp.Symbol) else (1, 0, 0)
        elif isinstance(e, ExprCondPair):
            # Only the value is differentiated; the condition is carried over as it is.
            value, cond = est(e.args[0]), est(e.args[1])
            out = (min(_CAP, 1 + value[0] + cond[0]), value[1] and 1 + value[1] + cond[0],
                   value[2] and 1 + value[2] + cond[0])
        else:
            parts = [est(a) for a in e.args]
            size = min(_CAP, 1 + sum(p[0] for p in parts))
            varying = [p for p in parts if p[1]]
            if isinstance(e, sp.Add | sp.Piecewise):
                d1 = 1 + sum(p[1] for p in varying)
                d2 = 1 + sum(p[2] for p in varying)
            elif not varying:
                d1 = d2 = 0
            else:
                # Product and chain rules: each varying argument's derivative times a copy of
                # the node (k terms), and at second order every pair of them (k^2 terms).
                k = len(varying)
                d1 = sum(p[1] for p in varying) + k * (size + 2)
                d2 = (sum(p[2] + 2 * p[1] for p in varying) + k * k * (size + 2)
                      + 2 * k * sum(p[1] for p in varying))
            out = (size, min(_CAP, d1), min(_CAP, d2))
        memo[e] = out
        return out

    return est(expr)[2]


def _lower(e: sp.Basic, memo: dict) -> sp.Basic:
    if e in memo:
        return memo[e]
    if not e.args or isinstance(e, sp.logic.boolalg.Boolean):
        # Conditions are never differentiated, and a Piecewise inside one makes SymPy solve
        # inequalities on every construction: min/max/abs stay as they are there.
        out = e
    else:
        args = [_lower(a, memo) for a in e.args]
        if isinstance(e, sp.Max | sp.Min):
            # Operand i wins where it is at least every later operand (and no earlier one
            # won): the first that does is the extremum. Conditions are plain comparisons.
            wins = sp.Ge if isinstance(e, sp.Max) else sp.Le
            pairs = [(a, sp.And(*(wins(a, b) for b in args[i + 1:])))
                     for i, a in enumerate(args[:-1])]
            out = sp.Piecewise(*pairs, (args[-1], True))
        elif isinstance(e, sp.Abs):
            a = args[0]
            out = sp.Piecewise((a, a >= 0), (-a, True))
        elif all(x is y for x, y in zip(args, e.args, strict=True)):
            out = e
        else:
            out = e.func(*args)
    memo[e] = out
    return out


def piecewise_form(expr: sp.Basic) -> sp.Basic:
    """``expr`` with every ``Min``, ``Max`` and ``Abs`` rewritten as ``Piecewise``.

    ``max(a, b)`` becomes ``Piecewise((a, a >= b), (b, True))``, ``max(a, b, c)``
    ``Piecewise((a, (a >= b) & (a >= c)), (b, b >= c), (c, True))``, and ``abs(a)``
    ``Piecewise((a, a >= 0), (-a, True))``. The value is the same everywhere; the derivatives
    are then the branches' derivatives, with no ``Heaviside`` or ``DiracDelta`` (which
    SymPy's derivative of ``Max`` has). Conditions are left as they are (they are not
    differentiated). An expression without ``min``, ``max`` or ``abs`` is returned as is.

    Examples
    --------
    >>> rho = sp.Symbol("rho", positive=True)
    >>> pw = piecewise_form(sp.Max(1 / rho - 5, 0) ** 2)
    >>> isinstance(pw, sp.Piecewise), [pw.subs(rho, v) for v in (sp.Rational(1, 10), 1)]
    (True, [25, 0])
    >>> sp.diff(piecewise_form(sp.Max(1 / rho - 5, 0) ** 2), rho).has(sp.DiracDelta)
    False
    """
    return _lower(expr, {})


def _plain(expr: sp.Expr) -> sp.Expr:
    # The same formula over symbols without assumptions: SymPy's sign queries on positive
    # symbols (root isolation of every polynomial it meets) can make one derivative take
    # minutes, and these checks only need the structure and the constants.
    return expr.xreplace({s: sp.Dummy(str(s)) for s in expr.free_symbols})


def _check_cost(expr: sp.Expr, key: str, source: str) -> None:
    if _tower_height(expr) > MAX_TOWER:
        raise InvalidScenario(key, f"expression {_short(source)} nests exp and variable "
                                   f"powers deeper than {MAX_TOWER} levels")
    work = _work(piecewise_form(expr))
    if work > MAX_WORK:
        shown = f"{work:,}" if work < _CAP else "more than 10^12"
        raise InvalidScenario(key, f"expression {_short(source)} is too costly: its second "
                                   f"derivatives would have about {shown} terms (at most "
                                   f"{MAX_WORK:,})")


def _check_derivative_constants(expr: sp.Expr, key: str, source: str) -> None:
    # The simulator compiles the first derivatives; their constants are products of the
    # formula's (c * e for c * x^e), so they are checked too.
    lowered = piecewise_form(expr)
    for s in sorted(expr.free_symbols, key=str):
        d = sp.diff(lowered, s)
        for c in d.atoms(sp.Rational):
            if abs(c.p) >= MAX_CONSTANT or c.q >= MAX_CONSTANT:
                raise InvalidScenario(key, f"expression {_short(source)}: its derivative in "
                                           f"{s.name} has the constant {_show_constant(c)}, out of "
                                           "range (exact constants need numerator and "
                                           "denominator below 1e18: write fewer digits)")


def _short(source: str) -> str:
    text = source.replace("\n", " ")
    return repr(text if len(text) <= 40 else text[:37] + "...")


def parse_expression(text: object, *, key: str, variables: Mapping[str, sp.Symbol]
                     ) -> ParsedExpression:
    """Parse ``text`` with the restricted grammar into SymPy, over ``variables``.

    Parameters
    ----------
    text
        The formula. Anything but a string is rejected.
    key
        The dotted scenario key it came from, named in every error.
    variables
        The names the formula may use and the SymPy symbols they stand for.

    Raises
    ------
    InvalidScenario
        On any input outside the grammar, naming ``key``, the column and the token.

    Examples
    --------
    >>> rho = sp.Symbol("rho", positive=True)
    >>> parse_expression("0.3/2*(1/rho - 5)^2", key="k", variables={"rho": rho}).expr
    3*(-5 + 1/rho)**2/20
    >>> parse_expression("__import__('os')", key="potential.expression",
    ...                  variables={})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidScenario: potential.expression: column 1: unknown function ...
    """
    if not isinstance(text, str):
        raise InvalidScenario(key, f"expected an expression string, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise InvalidScenario(key, f"expression longer than {MAX_LENGTH} characters "
                                   f"(got {len(text)})")
    if not text.strip():
        raise InvalidScenario(key, "expected an expression, got an empty string")
    for name in variables:
        if name in FUNCTIONS:
            raise ValueError(f"variable name {name!r} shadows a function")
    return _parse_cached(text, key, tuple(variables.items()))


@lru_cache(maxsize=256)
def _parse_cached(text: str, key: str, variables: tuple[tuple[str, sp.Symbol], ...]
                  ) -> ParsedExpression:
    # One parse per (text, key, variables): a sweep re-loads its scenario at every point,
    # and the models re-parse what the loader checked. A refusal is not cached; it recurs.
    symbols = dict(variables)
    tokens = _tokenize(text, key)
    tree = _Parser(tokens, key, frozenset(symbols)).parse()
    try:
        expr = _Builder(symbols, key).build(tree)
        if expr.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
            raise InvalidScenario(key, f"expression {_short(text)} is undefined (division by "
                                       "zero or infinity)")
        plain = _plain(expr)
        _check_cost(plain, key, text)
        _check_derivative_constants(plain, key, text)
    except (OverflowError, MemoryError, RecursionError, ZeroDivisionError, ValueError,
            TypeError) as exc:
        if isinstance(exc, InvalidScenario):
            raise
        raise InvalidScenario(key, f"cannot build {_short(text)}: "
                                   f"{type(exc).__name__}") from None
    return ParsedExpression(text, tree, expr)


def evaluate_mpmath(tree: tuple, values: Mapping[str, object]):
    """Evaluate a parsed tree in mpmath at ``values`` (name -> number), without SymPy.

    This is the independent second implementation that witness re-checks use.

    Examples
    --------
    >>> p = parse_expression("max(x, 2)^2 + piecewise(1, x < 0, 3)", key="k",
    ...                      variables={"x": sp.Symbol("x")})
    >>> float(evaluate_mpmath(p.tree, {"x": 3}))
    12.0
    """
    import mpmath

    def ev(node):
        kind = node[0]
        if kind == "num":
            return mpmath.mpf(node[1])
        if kind == "var":
            v = values[node[1]]
            return v if isinstance(v, mpmath.mpf) else mpmath.mpf(v)
        if kind == "neg":
            return -ev(node[1])
        if kind in "+-*/^":
            a, b = ev(node[1]), ev(node[2])
            return {"+": lambda: a + b, "-": lambda: a - b, "*": lambda: a * b,
                    "/": lambda: a / b, "^": lambda: mpmath.power(a, b)}[kind]()
        if kind == "rel":
            a, b = ev(node[2]), ev(node[3])
            return {"<": a < b, "<=": a <= b, ">": a > b, ">=": a >= b}[node[1]]
        name, args = node[1], node[2]
        if name == "piecewise":
            for k in range(0, len(args) - 1, 2):
                if ev(args[k + 1]):
                    return ev(args[k])
            return ev(args[-1])
        vals = [ev(a) for a in args]
        if name == "min":
            return min(vals)
        if name == "max":
            return max(vals)
        fn = {"exp": mpmath.exp, "log": mpmath.log, "sqrt": mpmath.sqrt, "sin": mpmath.sin,
              "cos": mpmath.cos, "tanh": mpmath.tanh, "abs": abs}[name]
        return fn(vals[0])

    return ev(tree)


_NUMPY_UNARY = {"exp": np.exp, "log": np.log, "sqrt": np.sqrt, "sin": np.sin, "cos": np.cos,
                "tanh": np.tanh, "abs": np.abs}
_NUMPY_RELATIONS = {"<": np.less, "<=": np.less_equal, ">": np.greater,
                    ">=": np.greater_equal}


def evaluate_numpy(tree: tuple, values: Mapping[str, np.ndarray]) -> np.ndarray:
    """Evaluate a parsed tree on float arrays, with real semantics, without SymPy.

    ``values`` maps every variable of the tree to an array (all of one shape). Where a step
    is not real (``sqrt`` or ``log`` of a negative number, a negative number to a fractional
    power, ``0/0``) the result is NaN; where it overflows, infinite. A ``piecewise``
    condition that is NaN where it is reached makes the result NaN there: the branch taken
    would depend on a complex value. The branches a sample does not take do not matter.

    Examples
    --------
    >>> p = parse_expression("piecewise(sqrt(1 - x), x <= 1, 0)", key="k",
    ...                      variables={"x": sp.Symbol("x")})
    >>> evaluate_numpy(p.tree, {"x": np.array([0.0, 0.75, 2.0])}).tolist()
    [1.0, 0.5, 0.0]
    """
    shape = np.broadcast_shapes(*(np.shape(v) for v in values.values()))

    def ev(node) -> np.ndarray:
        kind = node[0]
        if kind == "num":
            return np.full(shape, float(sp.Rational(node[1])))
        if kind == "var":
            return np.broadcast_to(np.asarray(values[node[1]], dtype=float), shape)
        if kind == "neg":
            return -ev(node[1])
        if kind in "+-*/^":
            a, b = ev(node[1]), ev(node[2])
            if kind == "+":
                return a + b
            if kind == "-":
                return a - b
            if kind == "*":
                return a * b
            return a / b if kind == "/" else np.power(a, b)
        name, args = node[1], node[2]
        if name == "piecewise":
            out = np.full(shape, np.nan)
            pending = np.ones(shape, dtype=bool)
            for k in range(0, len(args) - 1, 2):
                _, op, left, right = args[k + 1][:4]
                lhs, rhs = ev(left), ev(right)
                bad = pending & (np.isnan(lhs) | np.isnan(rhs))
                take = pending & ~bad & _NUMPY_RELATIONS[op](lhs, rhs)
                out = np.where(take, ev(args[k]), out)
                pending &= ~(take | bad)
            return np.where(pending, ev(args[-1]), out)
        vals = [ev(a) for a in args]
        if name in ("min", "max"):
            fold = np.minimum if name == "min" else np.maximum  # both propagate NaN
            out = vals[0]
            for v in vals[1:]:
                out = fold(out, v)
            return out
        return _NUMPY_UNARY[name](vals[0])

    with np.errstate(all="ignore"):
        return np.asarray(ev(tree), dtype=float)


def check_real(parsed: ParsedExpression, values: Mapping[str, np.ndarray], *, key: str,
               domain: str) -> None:
    """Raise :class:`InvalidScenario` unless ``parsed`` is real and finite at every sample.

    ``values`` holds one array per variable of the formula (the samples, all of one shape);
    ``domain`` says in words where they were drawn, for the message, which names the first
    failing sample. The formula is evaluated by :func:`evaluate_numpy`.

    Examples
    --------
    >>> x = sp.Symbol("x", real=True)
    >>> p = parse_expression("sqrt(1 - x)", key="k", variables={"x": x})
    >>> check_real(p, {"x": np.array([0.0, 1.0, 2.0])}, key="k",
    ...            domain="x in [0, 2]")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidScenario: k: not real at x=2 (got nan): 'sqrt(1 - x)' must be ...
    """
    used = {name: values[name] for name in sorted(parsed.variables)}
    if not used:
        used = {"_": np.zeros(1)}  # a constant formula: one sample
    result = evaluate_numpy(parsed.tree, used)
    bad = ~np.isfinite(result)
    if not bad.any():
        return
    at = np.unravel_index(int(np.argmax(bad)), result.shape)
    point = ", ".join(f"{n}={float(np.broadcast_to(v, result.shape)[at]):.6g}"
                      for n, v in used.items() if n != "_")
    value = float(result[at])
    what = "not real" if math.isnan(value) else "not finite"
    where = f" at {point}" if point else ""
    raise InvalidScenario(key, f"{what}{where} (got {value}): {_short(parsed.source)} must be "
                               f"real and finite for {domain}")
