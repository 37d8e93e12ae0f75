"""apfcheck.equilibria.scale_free: the navigation function's critical points on its scale-free
map F = kappa beta grad(gamma) - gamma grad(beta), and the facts the enumeration rests on."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from apfcheck.equilibria._codac import interval_rounding
from apfcheck.equilibria.certify import interval_model
from apfcheck.equilibria.intervals import IntervalModel
from apfcheck.equilibria.scale_free import NavigationFieldModel, critical_point_model_for
from apfcheck.potential.families import navigation_parts
from apfcheck.scenario import load_scenario, loads_scenario

TREES = [(-0.4, 0.3, 0.1), (0.3, 0.35, 0.12), (0.0, -0.4, 0.1)]
GOAL = (0.6, -0.6)


def sphere_world(kappa: int):
    doc = ('name = "sphere-world"\n[potential]\nrepulsive = "navigation-function"\n'
           f"kappa = {kappa}\n")
    for x, y, r in TREES:
        doc += f"[[trees]]\ncenter = [{x}, {y}]\nradius = {r}\n"
    doc += f"[dock]\ncenter = [{GOAL[0]}, {GOAL[1]}]\n[robots]\ncount = 1\nbattery = [90]\n"
    return loads_scenario(doc)


def test_the_gradient_factors_through_the_map_for_any_gamma_beta_and_kappa():
    # The identity behind the whole module, for symbolic kappa and arbitrary gamma and beta:
    # grad U = (gamma^kappa + beta)^(-1/kappa - 1) / kappa * (kappa beta gamma' - gamma beta').
    x = sp.Symbol("x", real=True)
    k = sp.Symbol("kappa", positive=True)
    g = sp.Function("gamma", positive=True)(x)
    b = sp.Function("beta", positive=True)(x)
    s = g**k + b
    u = g / s ** (1 / k)
    f = k * b * sp.diff(g, x) - g * sp.diff(b, x)
    assert sp.simplify(sp.diff(u, x) - s ** (-1 / k - 1) / k * f) == 0


@pytest.mark.parametrize("kappa", [1, 10])
def test_the_models_map_is_a_positive_multiple_of_the_models_gradient(kappa):
    im = NavigationFieldModel.from_scenario(sphere_world(kappa))
    m = im.model
    x, y, gx, gy = m.symbols
    gamma, factors = navigation_parts(m.family, *m.symbols)
    scale = (gamma**kappa + sp.Mul(*factors)) ** sp.Rational(-1 - kappa, kappa) / kappa
    grad = list(m.gradient)
    for p in [(sp.Rational(1, 3), sp.Rational(-1, 5)), (sp.Rational(-7, 10), sp.Rational(2, 5)),
              (sp.Rational(1, 10), sp.Rational(3, 4))]:
        subs = {x: p[0], y: p[1], gx: sp.Rational(3, 5), gy: sp.Rational(-3, 5)}
        c = sp.N(scale.subs(subs), 40)
        assert c > 0
        for gu, f in zip(grad, im.field, strict=True):
            gu_v, f_v = sp.N(gu.subs(subs), 40), sp.N(f.subs(subs), 40)
            assert abs(gu_v - c * f_v) <= sp.Float("1e-35") * (1 + abs(gu_v))


def test_at_a_critical_point_the_hessian_is_the_same_positive_multiple_of_the_jacobian():
    # Hess U = c DF + F (grad c)^T, and F = 0 there: Hess U = c DF, c > 0, DF symmetric.
    im = interval_model(sphere_world(10))
    rep_point = np.array([-0.12417947929832499, -0.33050782822629254])  # a saddle
    from apfcheck.equilibria.candidates import newton_refine

    p = newton_refine(im.newton_field, rep_point[None, :], GOAL, iterations=5)[0]
    h = im.model.numpy.hessian(p, np.array(GOAL))
    j = im.newton_field.hessian(p, np.array(GOAL))
    ratio = h / j
    assert np.all(ratio > 0) and np.allclose(ratio, ratio[0, 0], rtol=1e-6)
    assert abs(j[0, 1] - j[1, 0]) <= 1e-9 * np.abs(j).max()
    assert np.linalg.det(h) < 0 and np.linalg.det(j) < 0  # a saddle either way


def test_enclosures_contain_sampled_values_of_the_map_and_its_jacobian():
    im = NavigationFieldModel.from_scenario(sphere_world(10))
    rng = np.random.default_rng(19)
    f = im.newton_field
    checked = 0
    for width in (0.3, 0.05, 1e-3):
        for _ in range(40):
            lo = rng.uniform(-1.0, 1.0 - width, size=2)
            bounds = ((lo[0], lo[0] + width), (lo[1], lo[1] + width))
            pts = lo + width * rng.uniform(size=(30, 2))
            free = np.array([all(math.dist(q, t[:2]) > t[2] for t in TREES) for q in pts])
            vals, jacs = f.gradient(pts, GOAL), f.hessian(pts, GOAL)
            with interval_rounding():
                enc = im.gradient(bounds, GOAL)
                jac = im.hessian(bounds, GOAL)
                d = im.directional(bounds, GOAL, (0.6, 0.8))
                box = [(enc[k].lb(), enc[k].ub()) for k in range(2)]
                jbox = [[(jac[i][k].lb(), jac[i][k].ub()) for k in range(2)] for i in range(2)]
                dbox = (d.lb(), d.ub())
            tol = 1e-9 * (1 + np.abs(vals).max())
            # F is enclosed on the box's part in the free space; DF on the whole box.
            for k in range(2):
                assert np.all(vals[free, k] >= box[k][0] - tol)
                assert np.all(vals[free, k] <= box[k][1] + tol)
            dv = vals[free] @ np.array([0.6, 0.8])
            assert np.all(dv >= dbox[0] - tol) and np.all(dv <= dbox[1] + tol)
            for i in range(2):
                for k in range(2):
                    assert np.all(jacs[:, i, k] >= jbox[i][k][0] - tol)
                    assert np.all(jacs[:, i, k] <= jbox[i][k][1] + tol)
            checked += int(free.sum())
    assert checked > 1000


def test_the_enumeration_uses_the_map_only_for_the_navigation_function():
    assert type(critical_point_model_for(load_scenario("paper"))) is IntervalModel
    assert isinstance(critical_point_model_for(sphere_world(10)), NavigationFieldModel)
    assert IntervalModel.field_notes == ()
    with pytest.raises(ValueError, match="navigation-function"):
        NavigationFieldModel.from_scenario(load_scenario("paper"))


def test_the_map_stays_scale_free_as_kappa_grows():
    # kappa is a coefficient of F, not an exponent: its degree is 2 M + 3 for every kappa.
    for kappa in (2, 10, 1000):
        im = NavigationFieldModel.from_scenario(sphere_world(kappa))
        x, y, _, _ = im.model.symbols
        for c in im.field:
            assert sp.Poly(sp.expand(c), x, y).total_degree() == 2 * len(TREES) + 3
