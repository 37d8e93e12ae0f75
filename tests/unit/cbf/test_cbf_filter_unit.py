"""Unit tests of apfcheck.cbf: barriers, validation, statuses, fallback, cvxpy DPP caching."""

import dataclasses

import numpy as np
import pytest

from apfcheck.cbf import (
    FilterEvent,
    boundary_barriers,
    class_k,
    obstacle_barriers,
    pair_barriers,
    robotarium_certificate,
    safety_filter,
    split_pairs,
)
from apfcheck.cbf import qp as cbf_qp
from apfcheck.errors import InvalidArgument

P2 = np.array([[0.0, 0.0], [0.2, 0.0]])
HEAD_ON = np.array([[1.0, 0.0], [-1.0, 0.0]])


def _finite_difference_grad(f, p, k):
    eps = 1e-6
    g = np.zeros(2)
    for axis in range(2):
        q1, q2 = p.copy(), p.copy()
        q1[k, axis] += eps
        q2[k, axis] -= eps
        g[axis] = (f(q1) - f(q2)) / (2 * eps)
    return g


def test_pair_barrier_values_and_gradients_match_finite_differences():
    rng = np.random.default_rng(0)
    p = rng.uniform(-1, 1, (4, 2))
    rows = pair_barriers(p, d_min=0.3)
    for r in range(len(rows)):
        i, j = rows.i[r], rows.j[r]

        def h(q, i=i, j=j):
            return float(((q[i] - q[j]) ** 2).sum() - 0.09)

        assert rows.h[r] == pytest.approx(h(p))
        np.testing.assert_allclose(rows.grad_i[r], _finite_difference_grad(h, p, i), atol=1e-6)
        np.testing.assert_allclose(rows.grad_j[r], _finite_difference_grad(h, p, j), atol=1e-6)


def test_obstacle_and_boundary_barriers():
    p = np.array([[0.5, 0.25]])
    obs = obstacle_barriers(p, np.array([[0.0, 0.25, 0.1]]))
    assert obs.h.tolist() == pytest.approx([0.25 - 0.01])
    assert obs.grad_i.tolist() == [[1.0, 0.0]]
    bnd = boundary_barriers(p, np.array([-1.0, 1.0, -0.5, 0.5]))
    assert bnd.h.tolist() == pytest.approx([1.5, 0.5, 0.75, 0.25])
    assert bnd.j.tolist() == [-1, -1, -1, -1]


def test_split_pairs_halves_add_up_to_the_pair_row():
    rows = pair_barriers(np.array([[0.0, 0.0], [0.3, 0.1], [1.0, 1.0]]), d_min=0.1)
    split, scale = split_pairs(rows, share=0.5)
    assert len(split) == 2 * len(rows)
    np.testing.assert_allclose(split.grad_i[: len(rows)], rows.grad_i)
    np.testing.assert_allclose(split.grad_i[len(rows):], rows.grad_j)
    assert np.all(split.j == -1) and np.all(scale == 0.5)


def test_class_k_forms_and_unknown_form():
    assert class_k(np.array([2.0]), form="linear", gain=3.0).tolist() == [6.0]
    assert class_k(np.array([2.0]), form="robotarium", gain=3.0).tolist() == [24.0]
    with pytest.raises(InvalidArgument, match="form"):
        class_k(np.array([1.0]), form="cubic", gain=1.0)


def test_head_on_pair_has_the_closed_form_answer():
    r = safety_filter(P2, HEAD_ON, d_min=0.1, alpha=1.0)
    # 0.4 u0x - 0.4 u1x <= alpha h = 0.03 with the symmetric projection u0x = -u1x.
    np.testing.assert_allclose(r.u, [[0.0375, 0.0], [-0.0375, 0.0]], atol=1e-12)
    assert r.status == "optimal" and r.polished and r.max_violation <= 1e-12
    assert r.duals[0] == pytest.approx(4.8125)


def test_result_is_frozen_and_read_only():
    r = safety_filter(P2, HEAD_ON, d_min=0.1, alpha=1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.status = "x"
    with pytest.raises(ValueError):
        r.u[0, 0] = 1.0


def test_trivial_when_nominal_is_feasible():
    r = safety_filter(P2, np.zeros((2, 2)), d_min=0.1, alpha=1.0, max_speed=0.1)
    assert r.solver_status == "trivial" and r.u.tolist() == [[0.0, 0.0], [0.0, 0.0]]


def test_speed_bound_is_a_cone_not_a_box():
    r = safety_filter(np.array([[0.0, 0.0]]), np.array([[1.0, 1.0]]), d_min=0.1, alpha=1.0,
                      max_speed=0.1)
    np.testing.assert_allclose(r.u, [[0.1 / np.sqrt(2), 0.1 / np.sqrt(2)]], atol=1e-12)


def test_infeasible_outside_safe_set_falls_back_with_events():
    r = safety_filter([[0.0, 0.0], [0.08, 0.0]], np.zeros((2, 2)), d_min=0.11, alpha=10.0,
                      max_speed=0.1)
    assert r.status == "fallback" and r.fallback
    assert r.u.tolist() == [[0.0, 0.0], [0.0, 0.0]]
    kinds = [e.kind for e in r.events]
    assert kinds == ["unsafe_state", "fallback"]
    assert all(isinstance(e, FilterEvent) for e in r.events)
    assert "PrimalInfeasible" in r.events[1].detail


def test_robotarium_defaults_clip_and_cubic():
    r = robotarium_certificate(P2, HEAD_ON)
    assert r.u_nominal.tolist() == [[0.2, 0.0], [-0.2, 0.0]]
    h = 0.04 - 0.17 ** 2
    assert r.u[0, 0] == pytest.approx(100 * h ** 3 / 0.8, abs=1e-12)
    same = safety_filter(P2, HEAD_ON, form="robotarium")
    np.testing.assert_array_equal(same.u, r.u)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"d_min": None, "alpha": 1.0}, "d_min must be a positive finite number, got d_min=None"),
    ({"d_min": 0.1, "alpha": -1.0}, "alpha must be a positive finite number, got alpha=-1.0"),
    ({"d_min": 0.1, "alpha": 1.0, "max_speed": 0.0}, "max_speed"),
    ({"d_min": 0.1, "alpha": 1.0, "form": "cubic"}, "form must be one of"),
    ({"d_min": 0.1, "alpha": 1.0, "variant": "distributed"}, "variant"),
    ({"d_min": 0.1, "alpha": 1.0, "solver": "osqp"}, "solver"),
    ({"d_min": 0.1, "alpha": 1.0, "obstacles": [[0.0, 0.0]]}, "obstacles must have shape"),
    ({"d_min": 0.1, "alpha": 1.0, "obstacles": [[0.0, 0.0, -1.0]]}, "r_safe"),
    ({"d_min": 0.1, "alpha": 1.0, "bounds": [1.0, -1.0, -1.0, 1.0]}, "bounds must be"),
    ({"d_min": 0.1, "alpha": 1.0, "prune": 1}, "prune must be a bool"),
])
def test_bad_arguments_raise_invalid_argument_naming_them(kwargs, match):
    with pytest.raises(InvalidArgument, match=match):
        safety_filter(P2, HEAD_ON, **kwargs)


def test_bad_arrays_are_rejected():
    with pytest.raises(InvalidArgument, match="u_nominal must have shape"):
        safety_filter(P2, np.zeros((3, 2)), d_min=0.1, alpha=1.0)
    with pytest.raises(InvalidArgument, match="positions must be finite"):
        safety_filter([[0.0, np.nan], [1.0, 0.0]], np.zeros((2, 2)), d_min=0.1, alpha=1.0)
    with pytest.raises(InvalidArgument, match="positions must be a numeric array"):
        safety_filter("abc", np.zeros((2, 2)), d_min=0.1, alpha=1.0)


def test_cvxpy_problem_is_dpp_built_once_and_resolved():
    cbf_qp.clear_cache()
    rng = np.random.default_rng(3)
    for _ in range(3):
        p = rng.uniform(-1, 1, (4, 2))
        r = safety_filter(p, rng.normal(size=(4, 2)), d_min=0.05, alpha=1.0, max_speed=0.2,
                          solver="cvxpy")
        assert r.status in ("optimal", "optimal_inaccurate")
    assert len(cbf_qp._CACHE) == 1
    (problem,) = cbf_qp._CACHE.values()
    assert problem.problem.is_dpp()


def test_the_per_robot_qp_gives_each_robot_the_whole_margin():
    # Head-on pair, h = 0.2^2 - 0.1^2 = 0.03: one joint row (or two half rows) lets each robot
    # close at alpha h / (4 |d|) = 0.0375; §2.6's per-robot QP lets each take alpha h / (2 |d|).
    p = np.array([[0.0, 0.0], [0.2, 0.0]])
    u = np.array([[1.0, 0.0], [-1.0, 0.0]])
    speeds = {v: safety_filter(p, u, d_min=0.1, alpha=1.0, variant=v).u[0, 0]
              for v in ("centralised", "decentralised", "per-robot")}
    assert speeds["centralised"] == pytest.approx(0.0375, abs=1e-9)
    assert speeds["decentralised"] == pytest.approx(0.0375, abs=1e-9)
    assert speeds["per-robot"] == pytest.approx(0.075, abs=1e-9)
