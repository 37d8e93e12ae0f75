"""Known CBF traps that apfcheck must find: sampled-data overshoot, head-on deadlock, the
unicycle mapping and wheel cap applied after the filter, infeasibility outside the safe set."""

import numpy as np
import pytest

from apfcheck.cbf import safety_filter
from apfcheck.cbf.closed_loop import closed_loop
from apfcheck.cbf.search import (
    find_deadlock,
    find_invariance_violation,
    mp_unicycle_barrier,
    reference_filter,
)

SWAP_START = [[-0.5, 0.0], [0.5, 0.0]]
SWAP_GOALS = [[0.5, 0.0], [-0.5, 0.0]]


@pytest.mark.parametrize(("a", "violates"), [(0.5, False), (1.0, False), (1.5, True)])
def test_sampled_data_overshoot_exactly_when_alpha_dt_exceeds_one(a, violates):
    dt = 1.0
    r = closed_loop(SWAP_START, SWAP_GOALS, steps=40, dt=dt, d_min=0.11, alpha=a / dt,
                    max_speed=0.1, nominal_limit=0.1)
    assert bool(r.barrier.min() < -1e-9) is violates


def test_head_on_swap_deadlock_is_found_and_replays_with_slsqp():
    found, tried = find_deadlock(max_robots=3, dt=1.0, d_min=0.11, alpha=1.0, form="linear",
                                 max_speed=0.1, nominal_limit=0.1, k_att=1.0, max_examples=20,
                                 seed=1)
    assert found is not None and tried <= 20
    assert found.goal_gap > 0.11 and found.max_recent_speed < 1e-3
    # Independent replay of the last steps with SLSQP: the robots do not move.
    p = found.final.copy()
    for _ in range(5):
        u_nom = -(p - found.goals)
        u_nom *= np.minimum(1.0, 0.1 / np.linalg.norm(u_nom, axis=1))[:, None]
        p = p + reference_filter(p, u_nom, d_min=0.11, alpha=1.0, max_speed=0.1)
    assert np.abs(p - found.final).max() < 1e-6


def test_unicycle_mapping_and_wheel_cap_after_the_filter_break_invariance():
    # Nominal speeds up to the certificate's own clip (0.2) are enough to find it.
    found, worst = find_invariance_violation(
        n_robots=5, episodes=120, steps=60, dt=0.033, d_min=0.17, alpha=100.0,
        form="robotarium", nominal_limit=0.2, k_att=2.0, seed=1)
    assert found is not None and worst < 0
    before, after = mp_unicycle_barrier(
        found.axle, found.headings, found.u, dt=0.033, d_min=0.17, projection_distance=0.05,
        max_angular_speed=np.pi, max_wheel_speed=12.5, wheel_radius=0.016, base_length=0.105)
    assert before >= 0 > after
    # The same filtered input applied to single integrators keeps h >= 0: the mapping is at fault.
    points = found.axle + 0.05 * np.stack([np.cos(found.headings), np.sin(found.headings)], 1)
    nxt = points + 0.033 * found.u
    i, j = np.triu_indices(len(points), 1)
    assert (((nxt[i] - nxt[j]) ** 2).sum(1) - 0.17 ** 2).min() >= 0


def test_speed_bounded_qp_is_infeasible_just_outside_the_safe_set():
    r = safety_filter([[0.0, 0.0], [0.08, 0.0]], [[0.1, 0.0], [0.0, 0.0]], d_min=0.11,
                      alpha=10.0, max_speed=0.1)
    assert r.status == "fallback" and np.all(r.u == 0)
    without_bound = safety_filter([[0.0, 0.0], [0.08, 0.0]], [[0.1, 0.0], [0.0, 0.0]],
                                  d_min=0.11, alpha=10.0)
    assert without_bound.status == "optimal"
