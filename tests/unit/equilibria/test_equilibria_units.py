"""Unit tests of apfcheck.equilibria: goals, interval enclosures, Krawczyk, reports."""

import json

import numpy as np
import pytest

from apfcheck.equilibria import find_critical_points, krawczyk, resolve_goal
from apfcheck.equilibria.certify import Krawczyk, interval_model
from apfcheck.equilibria.grid import field_grid
from apfcheck.errors import InvalidArgument
from apfcheck.scenario import load_scenario

PAPER = load_scenario("paper")
CODE = load_scenario("paper-code")


@pytest.mark.parametrize("spec", ["fire:0", "fire:4", "fire:x", "dock2", "1,2,3", "a,b", "",
                                  "nan,1"])
def test_bad_goal_spec_names_goal_and_value(spec):
    with pytest.raises(InvalidArgument, match="goal") as info:
        resolve_goal(PAPER, spec)
    assert repr(spec) in str(info.value)


def test_goal_specs_resolve_to_scenario_positions():
    assert resolve_goal(CODE, "fire:3") == (0.5, 0.5)
    assert resolve_goal(CODE, "dock") == (0.9, -0.9)
    assert resolve_goal(CODE, " -0.25 , 0.5 ") == (-0.25, 0.5)


def _sample_boxes(rng, n, width):
    lo = rng.uniform(-1, 1 - width, size=(n, 2))
    return [((a, a + width), (b, b + width)) for a, b in lo]


@pytest.mark.parametrize("scenario", [PAPER, CODE], ids=["paper", "paper-code"])
def test_enclosures_contain_sampled_gradients_and_hessians(scenario):
    im = interval_model(scenario)
    f = im.model.numpy
    rng = np.random.default_rng(3)
    goal = (0.0, -0.5)
    boxes = _sample_boxes(rng, 60, 0.03)
    # Boxes that straddle a switching circle, where the hull of both branches is needed.
    for g in im.groups:
        for t in np.linspace(0, 2 * np.pi, 5, endpoint=False):
            c = np.array(g.center) + g.rho0[0] * np.array([np.cos(t), np.sin(t)])
            boxes.append(((c[0] - 0.01, c[0] + 0.01), (c[1] - 0.01, c[1] + 0.01)))
    for b in boxes:
        pts = np.column_stack([rng.uniform(*b[0], 40), rng.uniform(*b[1], 40)])
        grad = f.gradient(pts, np.array(goal))
        hess = f.hessian(pts, np.array(goal))
        G = im.gradient(b, goal)
        px, py = im.polar_gradient(b, goal)
        H = im.hessian(b, goal)
        for p, gv, hv in zip(pts, grad, hess, strict=True):
            if not np.all(np.isfinite(gv)):
                continue
            assert G[0].contains(gv[0]) and G[1].contains(gv[1]), (b, p)
            assert px.contains(gv[0]) and py.contains(gv[1]), (b, p)
            for i in range(2):
                for j in range(2):
                    assert H[i][j].contains(hv[i, j]), (b, p, i, j)


def test_krawczyk_proves_absence_and_uniqueness():
    im = interval_model(PAPER)
    assert krawczyk(im, ((0.85, 0.95), (-0.95, -0.85)), (0.9, -0.9))[0] is Krawczyk.UNIQUE
    assert krawczyk(im, ((0.5, 0.52), (0.5, 0.52)), (0.9, -0.9))[0] is Krawczyk.NONE


def test_paper_dock_report_is_complete_and_matches_design_json():
    rep = find_critical_points(PAPER, (0.9, -0.9))
    types = sorted(cp.type for cp in rep.critical_points)
    assert types == ["minimum", "saddle", "saddle"]
    assert rep.complete and rep.index_sum == rep.boundary_winding == -1
    assert all(cp.certified and cp.revalidated for cp in rep.critical_points)
    d = json.loads(json.dumps(rep.to_json_dict()))
    assert {"scenario", "goal", "critical_points", "index_sum", "boundary_winding",
            "complete"} <= set(d)
    cp = d["critical_points"][0]
    assert {"point", "type", "U", "hessian_eigenvalues", "certified", "enclosure"} <= set(cp)
    for c in rep.critical_points:
        (xlo, xhi), (ylo, yhi) = c.enclosure
        assert xlo <= c.point[0] <= xhi and ylo <= c.point[1] <= yhi


def test_exhausted_budget_is_reported_incomplete_with_boxes():
    rep = find_critical_points(PAPER, (0.9, -0.9), max_boxes=20, revalidate=False)
    assert not rep.complete
    assert rep.undecided


def test_bad_arguments_raise_before_work():
    with pytest.raises(InvalidArgument, match="goal"):
        find_critical_points(PAPER, (0.0, float("nan")))
    with pytest.raises(InvalidArgument, match="max_boxes"):
        find_critical_points(PAPER, (0.0, 0.0), max_boxes=0)
    with pytest.raises(InvalidArgument, match="n must be"):
        field_grid(PAPER, (0.0, 0.0), n=1)


def test_field_grid_matches_model_and_masks_trees():
    fg = field_grid(PAPER, (0.9, -0.9), n=41)
    assert fg.U.shape == (41, 41) and fg.grad.shape == (41, 41, 2)
    iy, ix = 7, 30
    q = np.array([fg.x[ix], fg.y[iy]])
    ref = interval_model(PAPER).model.numpy.gradient(q, np.array([0.9, -0.9]))
    assert np.allclose(fg.grad[iy, ix], ref)
    t = PAPER.trees[0].center
    ix = int(np.argmin(abs(fg.x - t[0])))
    iy = int(np.argmin(abs(fg.y - t[1])))
    assert not fg.free[iy, ix]


def test_a_parked_robot_adds_a_repeller_and_a_saddle_behind_it():
    rep = find_critical_points(PAPER, (0.9, -0.9), parked=[(0.3, 0.3)])
    assert rep.complete and rep.index_sum == rep.boundary_winding == -2
    assert sorted(cp.type for cp in rep.critical_points).count("saddle") == 3
    assert all(cp.revalidated for cp in rep.critical_points)


def test_c1_proof_sees_through_max_lowered_to_piecewise():
    import sympy as sp

    from apfcheck.equilibria.intervals import c1_expression_proved
    from apfcheck.expr import piecewise_form
    from apfcheck.potential.families import expression_symbols

    v = expression_symbols()
    rho, rho0, k = v["rho"], v["rho0"], v["k_rep"]
    khatib = k / 2 * sp.Max(1 / rho - 1 / rho0, 0) ** 2
    assert not c1_expression_proved(khatib)  # a raw Max is never proved
    assert c1_expression_proved(piecewise_form(khatib))
    assert not c1_expression_proved(piecewise_form(sp.Max(1 / rho - 1 / rho0, 0)))  # a kink
