"""Fuzzing the expression grammar: only InvalidScenario may escape, on any text.

Two generators: arbitrary text over an alphabet rich in the grammar's own characters and in
Python's (quotes, dots, colons, brackets), and token soups built from the grammar's words. A
parse that succeeds must give a SymPy expression over the allowed variables only.
"""

import numpy as np
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from apfcheck.errors import InvalidScenario
from apfcheck.expr import (
    MAX_CONSTANT,
    MAX_MINMAX_OPERANDS,
    MAX_TOWER,
    evaluate_numpy,
    parse_expression,
)
from apfcheck.scenario import loads_scenario

VARS = {name: sp.Symbol(name, positive=True) for name in ("rho", "rho0", "k_rep", "d_goal")}
ALPHABET = st.sampled_from([*"0123456789.eE+-*/^(),<>= _abcxyzrhoklgpdt'\"[]{}:;!@#$%&|~`\\\n\t",
                            "rho", "rho0", "k_rep", "d_goal", "exp", "log", "sqrt", "min",
                            "max", "piecewise", "abs", "__import__", "lambda", "os", "1e308",
                            "9" * 30])
TOKENS = st.sampled_from(["rho", "rho0", "k_rep", "d_goal", "1", "0", "0.5", "2", "1e-3",
                          "+", "-", "*", "/", "^", "(", ")", ",", "<", "<=", ">", ">=",
                          "exp(", "log(", "sqrt(", "sin(", "cos(", "tanh(", "abs(", "min(",
                          "max(", "piecewise(", "64", "65", "10"])


def _check(text: str) -> None:
    try:
        parsed = parse_expression(text, key="potential.expression", variables=VARS)
    except InvalidScenario as err:
        assert str(err).startswith("potential.expression: ")
        assert "\n" not in str(err)
        return
    assert isinstance(parsed.expr, sp.Basic)
    assert parsed.expr.free_symbols <= set(VARS.values())


@given(st.lists(ALPHABET, max_size=60).map("".join) | st.text(max_size=80))
def test_arbitrary_text_only_raises_invalid_scenario(text):
    _check(text)


@given(st.lists(TOKENS, max_size=40).map(" ".join))
def test_token_soups_only_raise_invalid_scenario(text):
    _check(text)


@given(st.lists(TOKENS, max_size=25).map(" ".join))
def test_through_the_scenario_loader(text):
    escaped = text.replace("\\", "\\\\").replace('"', '\\"')
    doc = f'name = "fuzz"\n[potential]\nrepulsive = "expression"\nexpression = "{escaped}"\n'
    try:
        loads_scenario(doc)
    except InvalidScenario as err:
        assert "\n" not in str(err)


# -------------------------------------------------------------------- what a formula costs
# Each bound of apfcheck.expr is exact: the hostile side is refused with a named one-line
# error, the other side parses. (Whether a formula is real on the free space is the loader's
# sampling check, exercised through loads_scenario below.)


def _outcome(text):
    try:
        parse_expression(text, key="potential.expression", variables=VARS)
    except InvalidScenario as err:
        assert "\n" not in str(err) and str(err).startswith("potential.expression: ")
        return str(err)
    return None


@given(st.integers(1, 99), st.integers(-40, 300))
def test_a_literal_is_refused_exactly_when_it_leaves_the_int64_safe_range(mantissa, exponent):
    value = sp.Integer(mantissa) * sp.Rational(10) ** exponent
    fits = abs(value.p) < MAX_CONSTANT and value.q < MAX_CONSTANT
    err = _outcome(f"{mantissa}e{exponent}*rho")
    assert (err is None) == fits, err
    if err is not None:
        assert "column 1: number out of range" in err


@given(st.lists(st.integers(0, 12), min_size=2, max_size=6))
def test_folded_constants_are_refused_before_they_grow(exponents):
    err = _outcome("*".join(f"1e{k}" for k in exponents) + "*rho")
    assert (err is None) == (sum(exponents) < 18), err


@given(st.sampled_from(["sqrt(-{c})", "log(-{c})", "(-{c})^(1/3)", "sqrt(-{c}*rho)",
                        "{c}*sqrt(-rho)", "(-{c})^0.5*rho", "sqrt(-rho)^3"]),
       st.integers(1, 10**6))
def test_complex_values_are_refused(form, c):
    err = _outcome(form.format(c=c / 1000))
    assert err is not None and "complex value" in err, err


@settings(max_examples=25)  # an accepted max of 8 operands costs ~0.3 s to build and check
@given(st.integers(2, 20), st.data(), st.sampled_from(["min", "max"]))
def test_min_max_are_refused_beyond_eight_merged_operands(n, data, fn):
    ops = [f"sin({k}*rho)" for k in range(1, n + 1)]
    if n >= 3 and data.draw(st.booleans(), label="nested"):
        split = data.draw(st.integers(2, n - 1), label="split")
        text = f"{fn}({fn}({', '.join(ops[:split])}), {', '.join(ops[split:])})"
    else:
        text = f"{fn}({', '.join(ops)})"
    err = _outcome(text)
    if n > MAX_MINMAX_OPERANDS:
        assert err is not None and f"of more than {MAX_MINMAX_OPERANDS} operands" in err, err
    else:
        assert err is None, err


@given(st.integers(1, 12), st.sampled_from(["rho", "d_goal", "(rho + 1)", "k_rep"]),
       st.sampled_from(["power", "exp"]))
def test_towers_are_refused_beyond_three_levels(n, base, style):
    if style == "power":
        text, height = "^".join([base] * n), n - 1
    else:
        text, height = "exp(" * n + base + ")" * n, n
    err = _outcome(text)
    if height > MAX_TOWER:
        assert err is not None and "nests exp and variable powers" in err, err
    else:
        assert err is None, err


HOSTILE = st.sampled_from([
    "1e19", "1e300", "1e17*1e17", "sqrt(-1)", "sqrt(-rho)", "log(rho - 1)", "sqrt(rho - 2)",
    "max(sin(rho), sin(2*rho), sin(3*rho))", "rho^rho^rho", "exp(exp(rho))", "1/d_goal",
    "exp(1/rho^2)", "abs(rho - rho0)", "piecewise(1, rho < rho0, 0)", "k_rep", "rho0/rho",
    "exp(40*log(3))", "tanh(d_goal)", "(1/rho - 1/rho0)^2",
])


@settings(max_examples=60)
@given(st.lists(HOSTILE, min_size=1, max_size=5), st.lists(st.sampled_from("+*/^-"),
                                                            min_size=4, max_size=4))
def test_hostile_compositions_load_or_are_refused_in_one_named_line(parts, ops):
    text = parts[0]
    for op, part in zip(ops, parts[1:], strict=False):
        text = f"({text}){op}({part})"
    doc = f'name = "fuzz"\n[potential]\nrepulsive = "expression"\nexpression = "{text}"\n'
    try:
        s = loads_scenario(doc)
    except InvalidScenario as err:
        assert "\n" not in str(err) and str(err).startswith("potential.expression: ")
        return
    # Loaded: real and finite on the loader's samples, by an independent evaluation.
    parsed = parse_expression(text, key="potential.expression", variables=VARS)
    rho = np.geomspace(2.83e-3, 2.83, 40)
    values = {"rho": rho, "d_goal": rho[::-1], "rho0": np.full(40, s.potential.rho0),
              "k_rep": np.full(40, s.potential.k_rep)}
    assert np.isfinite(evaluate_numpy(parsed.tree, values)).all()
