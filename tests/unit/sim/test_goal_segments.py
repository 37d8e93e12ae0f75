"""An episode cut at its goal switches, and the exact J of each piece (Theorem 2's bound)."""

import dataclasses
import itertools

import numpy as np
import pytest
import sympy as sp

from apfcheck.errors import InvalidArgument
from apfcheck.potential import JointPotentialModel, PotentialModel
from apfcheck.potential.symbolic import exact
from apfcheck.scenario import load_scenario
from apfcheck.sim import simulate
from apfcheck.sim.goal_segments import GoalSegment, goal_segments, segment_energy


@pytest.fixture(scope="module")
def paper():
    return load_scenario("paper")


@pytest.fixture(scope="module")
def run(paper):
    return simulate(paper, steps=800, record=True)


def test_segments_start_where_a_goal_changes_and_tile_the_episode(run):
    segs = goal_segments(run)
    assert segs[0].start == 0 and segs[-1].end == run.steps_run
    assert all(a.end == b.start for a, b in itertools.pairwise(segs))
    for seg in segs:
        # Row start + 1 holds the goals pursued from the segment's first state on.
        row = seg.start + 1
        for i, goal in enumerate(seg.goals):
            if goal is not None:
                assert tuple(run.targets[row, i]) == goal
        # Seeking and extinguishing the same fire do not cut the episode.
        changed = [tuple(map(tuple, run.targets[t])) for t in range(seg.start + 1, seg.end + 1)
                   if "still" not in seg.roles]
        assert len(set(changed)) <= 1
    # The first fire goes out at row 497: the goals switch there, at state 497.
    assert segs[1].start == 497 and segs[1].goals[2] != segs[0].goals[2]


def test_idle_robots_hold_still_or_only_repel_as_sim_idle_says(paper, run):
    last = goal_segments(run)[-1]
    assert last.roles == ("still",) * 5 and last.moving == ()
    avoid = dataclasses.replace(paper, sim=dataclasses.replace(paper.sim, idle="avoid"))
    segs = goal_segments(simulate(avoid, steps=800, record=True))
    assert "repel" in segs[-1].roles and segs[-1].goals[segs[-1].roles.index("repel")] is None


def test_segment_energy_is_the_joint_potential_when_every_robot_has_a_goal(paper, run):
    seg = goal_segments(run)[0]
    pts = run.control_points[0]
    joint = JointPotentialModel.from_scenario(paper)
    values = {v: exact(float(c)) for v, c in zip(joint.positions, pts.ravel(), strict=True)}
    values |= {v: exact(c) for v, c in zip(joint.goals, np.ravel(seg.goals), strict=True)}
    assert sp.simplify(segment_energy(paper, pts, seg) - joint.expr.xreplace(values)) == 0


def test_segment_energy_leaves_out_what_holds_still(paper):
    # Robot 2 holds still inside tree 1's reach and 0.1 from robot 3, which also holds still:
    # neither its tree term nor the still pair enters J; the pair with moving robot 1 does.
    tree = paper.trees[0].center
    pts = [[tree[0] + 0.1, tree[1] + 0.1], [tree[0] + 0.1, tree[1]], [tree[0] + 0.1, tree[1] - 0.1]]
    seg = GoalSegment(0, 1, ("goal", "still", "still"), (tuple(pts[0]), None, None))
    k, rho0 = exact(paper.potential.k_rep), exact(paper.potential.rho0)
    expected = k / 2 * (1 / sp.Rational(1, 10) - 1 / rho0) ** 2  # pair (1, 2) only
    tree_term_1 = PotentialModel.from_scenario(paper).value_at(pts[0], goal=pts[0])
    got = segment_energy(paper, pts, seg)
    assert sp.simplify(got - expected - tree_term_1) == 0


def test_segment_energy_is_infinite_on_a_pole(paper):
    # A robot on a tree centre: J has no finite value, so Theorem 2 gives no bound there.
    seg = GoalSegment(0, 1, ("goal", "goal"), ((0.0, 0.0), (0.0, 0.0)))
    energy = segment_energy(paper, [paper.trees[0].center, [0.5, 0.5]], seg)
    assert sp.N(energy, 30).is_finite is False


def test_bad_inputs_are_rejected(paper):
    with pytest.raises(InvalidArgument, match="record=True"):
        goal_segments(simulate(paper, steps=5, record=False))
    with pytest.raises(InvalidArgument, match=r"points.shape=\(1, 2\)"):
        segment_energy(paper, [[0.0, 0.0]], GoalSegment(0, 1, ("still", "still"), (None, None)))
