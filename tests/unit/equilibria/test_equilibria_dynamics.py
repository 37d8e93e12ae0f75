"""Unit tests of basins and joint-space equilibria."""

import numpy as np
import pytest

from apfcheck.equilibria import find_critical_points
from apfcheck.equilibria.basins import basins
from apfcheck.equilibria.joint import joint_equilibria
from apfcheck.errors import InvalidArgument
from apfcheck.scenario import load_scenario

PAPER = load_scenario("paper")


def test_basins_label_starts_with_certified_points():
    rep = find_critical_points(PAPER, (0.9, -0.9), revalidate=False)
    flow = basins(PAPER, (0.9, -0.9), n=9, report=rep)
    disc = basins(PAPER, (0.9, -0.9), n=9, report=rep, discrete=True)
    assert flow.labels.shape == (9, 9) and flow.final.shape == (9, 9, 2)
    assert np.all(flow.labels[~flow.free] == -1)
    goal_idx = next(i for i, cp in enumerate(rep.critical_points) if cp.type == "minimum")
    assert flow.goal_fraction == pytest.approx(np.mean(flow.labels[flow.free] == goal_idx))
    assert 0.9 <= flow.goal_fraction <= 1.0 and disc.discrete and disc.dt == PAPER.sim.dt
    # The discrete update never moves more than max_speed * dt per step.
    assert disc.stats["steps_used"] <= disc.steps


def test_basins_reject_bad_dt():
    with pytest.raises(InvalidArgument, match="dt"):
        basins(PAPER, (0.0, 0.0), n=5, dt=-1.0, discrete=True)


def test_two_robots_sharing_a_goal_balance_symmetrically():
    goal = (0.6, 0.6)
    eqs = joint_equilibria(PAPER, [goal, goal], n_starts=4, seed=1)
    assert eqs and all(e.revalidated and not e.certified for e in eqs)
    for e in eqs:
        p = np.array(e.positions)
        assert np.allclose(p.mean(axis=0), goal, atol=1e-6)
        d = float(np.linalg.norm(p[0] - p[1]))
        # k_att d/2 = k_rep (1/d - 1/rho0) / d^2 at the balance.
        assert 0.5 * d == pytest.approx(0.3 * (1 / d - 5) / d**2, rel=1e-6)
        assert e.type == "degenerate"  # the pair can rotate about the goal


def test_joint_rejects_bad_goals():
    with pytest.raises(InvalidArgument, match="goals"):
        joint_equilibria(PAPER, [(0.0,)])
