"""Unit tests of the fast path: exact pruning, the cached small-problem solver, the polish,
and the symbolic sampled-data results."""

import numpy as np
import sympy as sp

from apfcheck.cbf import fast, safety_filter
from apfcheck.cbf.barriers import pair_barriers
from apfcheck.cbf.sampled import continuous_invariance, feasibility_at_zero, sampled_condition


def _spread(n, rng, spacing=0.25):
    pts = []
    while len(pts) < n:
        q = rng.uniform(-1.5, 1.5, 2)
        if all(np.hypot(*(q - p)) > spacing for p in pts):
            pts.append(q)
    return np.array(pts)


def test_speed_bound_prunes_far_pairs_and_keeps_the_answer():
    rng = np.random.default_rng(4)
    p = _spread(30, rng)
    u = -0.3 * p
    pruned = safety_filter(p, u, d_min=0.2, alpha=1.0, max_speed=0.1)
    full = safety_filter(p, u, d_min=0.2, alpha=1.0, max_speed=0.1, prune=False)
    assert pruned.n_pruned > len(pruned.rows) // 2
    assert full.n_pruned == 0
    np.testing.assert_allclose(pruned.u, full.u, atol=1e-10)


def test_ball_test_prunes_without_speed_bound_only_inside_the_safe_set():
    rows = pair_barriers(np.array([[0.0, 0.0], [0.3, 0.0], [3.0, 0.0]]), d_min=0.2)
    u = np.full((3, 2), 0.05)
    keep = fast.prune_rows(rows, rows.h, u, max_speed=None)
    assert keep.tolist() == [True, False, False]  # only the close pair can bind
    unsafe = rows.h.copy()
    unsafe[0] = -1.0  # 0 is no longer feasible, so the ball argument does not apply
    assert fast.prune_rows(rows, unsafe, u, max_speed=None).all()


def test_cached_small_solver_matches_a_fresh_solve():
    rng = np.random.default_rng(5)
    fast._SOLVER_CACHE.clear()
    for _ in range(4):
        p = _spread(5, rng, spacing=0.2)
        u = -0.5 * p
        small = safety_filter(p, u, d_min=0.17, alpha=1.0, max_speed=0.15)
        fresh = safety_filter(p, u, d_min=0.17, alpha=1.0, max_speed=0.15, solver="cvxpy")
        np.testing.assert_allclose(small.u, fresh.u, atol=1e-9)
    assert len(fast._SOLVER_CACHE) == 1


def test_polish_rejects_a_wrong_active_set_guess_and_recovers():
    rows = pair_barriers(np.array([[0.0, 0.0], [0.2, 0.0]]), d_min=0.1)
    u_nom = np.array([[1.0, 0.0], [-1.0, 0.0]])
    # Start from u_nom itself: the row is violated there, so the correction must add it.
    u, duals = fast.polish(rows, rows.h, u_nom, u_nom, max_speed=None)
    np.testing.assert_allclose(u, [[0.0375, 0.0], [-0.0375, 0.0]], atol=1e-12)
    assert duals[0] > 0


def test_continuous_time_identities_reduce_to_zero():
    c = continuous_invariance()
    assert c.chain_rule == 0 and c.comparison_linear == 0 and c.cubic_solution == 0
    assert c.holds


def test_sampled_condition_is_alpha_dt_at_most_one():
    c = sampled_condition()
    a, h, d = sp.symbols("a h d_min", positive=True)
    assert sp.simplify(c.worst_case - h * (1 - a + a ** 2 * h / (4 * (h + d ** 2)))) == 0
    assert c.vertex_branch == -d ** 2
    assert c.safe_for_a_le_1 and c.unsafe_for_a_gt_1
    # Numerical spot check of the threshold: a = 1.5, t = h/|d|^2 just below 4(a-1)/a^2.
    t = float(c.threshold.subs(a, 1.5)) * 0.9
    assert 1 - 1.5 + 1.5 ** 2 * t / 4 < 0


def test_zero_input_is_feasible_symbolically():
    assert all(feasibility_at_zero().values())
