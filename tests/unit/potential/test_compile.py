"""The numpy back end: one compilation per parametric template, and the compiled value,
gradient and Hessian equal the exact model at rational points for every parameter set."""

import tomllib

import numpy as np
import pytest
import sympy as sp

from apfcheck.potential import PotentialModel
from apfcheck.potential import compile as compile_mod
from apfcheck.scenario import dumps_scenario, load_scenario, parse


def _variant(name, **potential):
    doc = tomllib.loads(dumps_scenario(load_scenario(name)))
    doc["name"] = "variant"
    doc["potential"].update(potential)
    doc["trees"][0]["center"] = [0.123, -0.0456]
    return parse(doc)


@pytest.mark.parametrize("name", ["paper", "paper-code"])
def test_models_differing_only_in_numbers_share_one_compilation(name):
    a = PotentialModel.from_scenario(_variant(name, k_rep=0.17, rho0=0.23))
    b = PotentialModel.from_scenario(_variant(name, k_rep=0.31, rho0=0.19))
    assert a.parametric[0] == b.parametric[0]  # one template
    fa, fb = (next(c.cell_contents for c in m.numpy._value.__closure__
                   if callable(c.cell_contents)) for m in (a, b))
    assert fa is fb  # one lambdified function, bound to different numbers
    assert a.parametric[2] != b.parametric[2]


@pytest.mark.parametrize("name", ["paper", "paper-code"])
@pytest.mark.parametrize("k_rep, rho0", [(0.17, 0.23), (0.31, 0.19)])
def test_compiled_template_equals_the_exact_model(name, k_rep, rho0):
    m = PotentialModel.from_scenario(_variant(name, k_rep=k_rep, rho0=rho0))
    goal = (sp.Rational(-1, 4), sp.Rational(3, 10))
    # Points inside and outside the first tree's influence disc, off the switching circles.
    for p in [(sp.Rational(123, 1000) + sp.Rational(1, 10), sp.Rational(-456, 10000)),
              (sp.Rational(123, 1000) + sp.Rational(7, 20), sp.Rational(1, 7)),
              (sp.Rational(-3, 5), sp.Rational(-1, 3))]:
        sub = m.substitutions(p, goal)
        q, g = np.array([float(v) for v in p]), np.array([float(v) for v in goal])
        assert m.numpy.value(q, g) == pytest.approx(float(m.expr.subs(sub)), rel=1e-12)
        grad = [float(e.subs(sub)) for e in m.gradient]
        assert m.numpy.gradient(q, g) == pytest.approx(grad, rel=1e-10, abs=1e-12)
        hess = np.array([[float(e.subs(sub)) for e in row] for row in m.hessian.tolist()])
        assert np.allclose(m.numpy.hessian(q, g), hess, rtol=1e-9, atol=1e-10)


def test_the_compilation_cache_is_bounded():
    info = compile_mod._compiled.cache_info()
    assert info.maxsize is not None and info.currsize <= info.maxsize


def test_distribution_terms_lower_to_numpy_casadi_and_codac():
    # SymPy's derivatives of Max, Min and Abs contain Heaviside, sign and DiracDelta; every
    # back end evaluates them (DiracDelta as 0, its value off its measure-zero set).
    import casadi as ca

    from apfcheck.equilibria._codac import codac, interval_rounding
    from apfcheck.equilibria.intervals import sympy_to_codac

    x = sp.Symbol("x", real=True)
    exprs = [sp.Heaviside(x - 1), sp.sign(x - 1), sp.DiracDelta(x - 1) * 7 + x,
             sp.diff(sp.Max(x - 1, 0) ** 2, x, 2)]
    points = [0.5, 1.0, 2.0]
    want = [[0.0, 0.5, 1.0], [-1.0, 0.0, 1.0], points, [0.0, 0.5, 2.0]]  # H(0) = 1/2
    f = sp.lambdify([x], exprs, modules=compile_mod.NUMPY_MODULES)
    got = np.array([np.broadcast_to(v, (3,)) for v in f(np.array(points))])
    assert np.allclose(got, want)
    X = ca.SX.sym("x")
    g = ca.Function("g", [X], [ca.vertcat(*[compile_mod.sympy_to_casadi(e, {x: X})
                                            for e in exprs])])
    assert np.allclose(np.hstack([np.asarray(g(p)) for p in points]), want)
    with interval_rounding():
        V = codac.VectorVar(1)
        h = codac.AnalyticFunction([V], codac.vec(*[sympy_to_codac(e, {x: V[0]})
                                                    for e in exprs[:3]]))
        for p, column in zip(points, np.array(want).T, strict=True):
            box = h.eval(codac.EvalMode.NATURAL, codac.IntervalVector([[p, p]]))
            assert all(box[i].contains(column[i]) for i in range(3))
        across = h.eval(codac.EvalMode.NATURAL, codac.IntervalVector([[0.5, 2.0]]))
        assert across[0].lb() == 0.0 and across[0].ub() == 1.0  # the hull of both sides
