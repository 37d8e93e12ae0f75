"""The restricted expression grammar: what it accepts, what it builds, how it rejects."""

import mpmath
import numpy as np
import pytest
import sympy as sp

from apfcheck.errors import InvalidScenario
from apfcheck.expr import MAX_DEPTH, MAX_LENGTH, evaluate_mpmath, parse_expression

RHO, X = sp.Symbol("rho", positive=True), sp.Symbol("x", real=True)
VARS = {"rho": RHO, "x": X}


def parse(text):
    return parse_expression(text, key="potential.expression", variables=VARS)


@pytest.mark.parametrize(("text", "expected"), [
    ("0.3/2*(1/rho - 1/0.2)^2", sp.Rational(3, 20) * (1 / RHO - 5) ** 2),
    ("-x^2", -X**2),
    ("2^-1", sp.Rational(1, 2)),
    ("x^2^3", X**8),
    ("1e-3 * x", X / 1000),
    (".5 + 5.", sp.Rational(11, 2)),
    ("min(x, rho, 1)", sp.Min(X, RHO, 1)),
    ("abs(x) + sqrt(rho) + exp(x) + log(rho) + sin(x) + cos(x) + tanh(x)",
     sp.Abs(X) + sp.sqrt(RHO) + sp.exp(X) + sp.log(RHO) + sp.sin(X) + sp.cos(X) + sp.tanh(X)),
    ("piecewise(x, x < 1, 2*x, x >= 3, 0)",
     sp.Piecewise((X, X < 1), (2 * X, X >= 3), (0, True))),
])
def test_builds_the_sympy_expression(text, expected):
    assert sp.simplify(parse(text).expr - expected) == 0


@pytest.mark.parametrize(("text", "column", "token"), [
    ("__import__('os')", 1, "__import__"),
    ("a.b", 1, "a"),
    ("x.real", 2, "."),
    ("lambda: 1", 1, "lambda"),
    ("foo(x)", 1, "foo"),
    ("x**2", 2, "**"),
    ("x ; rho", 3, ";"),
    ("(x", 3, "end of expression"),
    ("x)", 2, ")"),
    ("exp", 1, "exp"),
    ("exp(x, rho)", 11, ")"),
    ("piecewise(x, x, 0)", 15, ","),
    ("1/(x - x)", 2, "/"),
    ("2^(10^10)", 2, "^"),
    ("1e999", 1, "1e999"),
])
def test_rejects_with_key_column_and_token(text, column, token):
    with pytest.raises(InvalidScenario) as info:
        parse(text)
    msg = str(info.value)
    assert msg.startswith("potential.expression: ")
    assert f"column {column}:" in msg
    assert repr(token) in msg
    assert "\n" not in msg


def test_length_and_depth_are_bounded():
    with pytest.raises(InvalidScenario, match="longer than"):
        parse("x+" * 50_000 + "x")
    assert len("x" * (MAX_LENGTH + 1)) > MAX_LENGTH
    with pytest.raises(InvalidScenario, match="nested deeper"):
        parse("(" * (MAX_DEPTH + 5) + "x" + ")" * (MAX_DEPTH + 5))
    with pytest.raises(InvalidScenario, match="nested deeper"):
        parse("-" * (MAX_DEPTH + 5) + "x")
    # Depth within the bound parses.
    assert parse("(" * 10 + "x" + ")" * 10).expr == X


def test_non_strings_are_rejected():
    for value in (1.0, None, ["x"], {"x": 1}):
        with pytest.raises(InvalidScenario, match="expected an expression string"):
            parse(value)


def test_mpmath_evaluation_agrees_with_sympy():
    text = "max(x, 0.5)^2 * exp(-rho) + piecewise(1/rho, rho <= 0.2, 0) - abs(x)/3"
    p = parse(text)
    for xv, rv in [(0.1, 0.15), (2.0, 0.3), (-1.5, 0.05)]:
        exact = p.expr.subs({X: sp.Rational(repr(xv)), RHO: sp.Rational(repr(rv))})
        ref = evaluate_mpmath(p.tree, {"x": mpmath.mpf(repr(xv)), "rho": mpmath.mpf(repr(rv))})
        assert abs(float(exact) - float(ref)) <= 1e-12 * max(1.0, abs(float(ref)))


def test_variables_lists_the_names_used():
    assert parse("x + 1").variables == frozenset({"x"})


# ---------------------------------------------------------------------- kinks and cost

def test_piecewise_form_keeps_values_and_drops_distributions():
    from apfcheck.expr import piecewise_form

    rho0 = sp.Rational(1, 5)
    expr = sp.Rational(3, 20) * sp.Max(1 / RHO - 1 / rho0, 0) ** 2 + sp.Abs(X - 1) \
        + sp.Min(X, RHO, 2)
    lowered = piecewise_form(expr)
    assert not lowered.has(sp.Max, sp.Min, sp.Abs)
    for xv, rv in [(0.3, 0.1), (1.7, 0.25), (-2.0, 3.0), (1.0, 0.2)]:
        pt = {X: sp.Rational(repr(xv)), RHO: sp.Rational(repr(rv))}
        assert expr.subs(pt) == lowered.subs(pt)
    hessian = sp.hessian(lowered, (X, RHO))
    assert not any(h.has(sp.DiracDelta, sp.Heaviside, sp.sign) for h in hessian)
    assert sp.hessian(expr, (X, RHO)).has(sp.DiracDelta)  # what SymPy gives without it


def test_numpy_evaluation_agrees_with_mpmath_and_is_nan_where_not_real():
    from apfcheck.expr import evaluate_numpy

    p = parse("max(x, 0.5)^2 * exp(-rho) + piecewise(sqrt(0.2 - rho), rho <= 0.2, 0) - abs(x)/3")
    xs, rs = [0.1, 2.0, -1.5], [0.15, 0.3, 0.05]
    got = evaluate_numpy(p.tree, {"x": np.array(xs), "rho": np.array(rs)})
    for k in range(3):
        ref = float(evaluate_mpmath(p.tree, {"x": mpmath.mpf(xs[k]), "rho": mpmath.mpf(rs[k])}))
        assert abs(got[k] - ref) <= 1e-12 * max(1.0, abs(ref))
    q = parse("piecewise(1, sqrt(x) < 1, 2) + log(rho)")
    out = evaluate_numpy(q.tree, {"x": np.array([-1.0, 0.25, 4.0]), "rho": np.array([1.0] * 3)})
    assert np.isnan(out[0]) and out[1:].tolist() == [1.0, 2.0]  # a complex condition is NaN


def test_check_real_names_the_first_failing_sample():
    from apfcheck.expr import check_real

    p = parse("1/(rho - 1)")
    check_real(p, {"rho": np.array([0.5, 2.0])}, key="k", domain="rho in [0.5, 2]")
    with pytest.raises(InvalidScenario, match=r"^k: not finite at rho=1 \(got inf\)"):
        check_real(p, {"rho": np.array([0.5, 1.0, 2.0])}, key="k", domain="rho in [0.5, 2]")


def test_work_estimate_grows_like_the_second_derivative():
    from apfcheck.expr import MAX_WORK, _plain, _work

    def work(text):
        return _work(_plain(parse(text).expr))

    assert work("rho") < work("sin(rho)") < work("sin(rho)*cos(rho)")
    products = [work("*".join(f"sin({k}*rho)" for k in range(1, n + 1))) for n in (2, 4, 8)]
    assert products[1] > 3 * products[0] and products[2] > 3 * products[1]  # ~ n^2 copies
    assert work("0.5*max(1/rho - 5, 0)^2") < MAX_WORK / 5


def test_piecewise_inside_a_condition_is_refused():
    with pytest.raises(InvalidScenario,
                       match=r"column 39: piecewise inside a piecewise condition .* token '<'"):
        parse("piecewise(1, piecewise(rho, x < 0, 1) < 2, 0)")
