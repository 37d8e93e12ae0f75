"""Rimon & Koditschek's sphere world (1992): the known answer for a navigation function.

With M disc obstacles inside the world disc and kappa large enough, the navigation function
has exactly one minimum, at the goal, and one saddle per obstacle, so the index sum is
1 - M. The certified enumeration must find exactly that, complete, with every point
re-validated in mpmath by the independent reference implementation.
"""

import math

import pytest

from apfcheck.equilibria import find_critical_points
from apfcheck.scenario import loads_scenario

OBSTACLES = [(-0.4, 0.3, 0.1), (0.3, 0.35, 0.12), (0.0, -0.4, 0.1)]
GOAL = (0.6, -0.6)


def sphere_world(m: int, kappa: int):
    doc = ('name = "sphere-world"\n[potential]\nrepulsive = "navigation-function"\n'
           f"kappa = {kappa}\n")
    for x, y, r in OBSTACLES[:m]:
        doc += f"[[trees]]\ncenter = [{x}, {y}]\nradius = {r}\n"
    doc += f"[dock]\ncenter = [{GOAL[0]}, {GOAL[1]}]\n[robots]\ncount = 1\nbattery = [90]\n"
    return loads_scenario(doc)


@pytest.mark.parametrize("m", [1, 2])
def test_sphere_world_has_one_minimum_and_m_saddles(m):
    rep = find_critical_points(sphere_world(m, 2), GOAL, revalidate=True, max_boxes=60_000)
    assert rep.complete, rep.notes
    types = sorted(cp.type for cp in rep.critical_points)
    assert types == ["minimum"] + ["saddle"] * m
    assert all(cp.certified and cp.revalidated for cp in rep.critical_points)
    goal_cp = rep.at_goal()
    assert goal_cp is not None and goal_cp.type == "minimum"
    assert rep.index_sum == rep.boundary_winding == 1 - m
    assert any("replaces the sum" in n for n in rep.notes)
    assert_one_saddle_behind_each_obstacle(rep, m)


def assert_one_saddle_behind_each_obstacle(rep, m):
    # Each saddle sits behind its own obstacle as seen from the goal: one per obstacle.
    behind = set()
    for cp in rep.critical_points:
        if cp.type == "saddle":
            k = min(range(m), key=lambda j: math.dist(cp.point, OBSTACLES[j][:2]))
            c = OBSTACLES[k][:2]
            assert ((cp.point[0] - c[0]) * (GOAL[0] - c[0])
                    + (cp.point[1] - c[1]) * (GOAL[1] - c[1])) < 0
            behind.add(k)
    assert behind == set(range(m))


def test_high_kappa_sphere_world_is_complete_on_the_scale_free_map():
    # At kappa = 10 the enclosures of grad U flatten with every power of kappa: on grad U
    # itself the paving settles 0 % of the arena in 73,472 boxes. On the polynomial map
    # kappa beta grad(gamma) - gamma grad(beta) (same zeros, types and windings) it needs
    # about 1,300 boxes; 3,000 leaves room.
    rep = find_critical_points(sphere_world(3, 10), GOAL, revalidate=True, max_boxes=3_000)
    assert rep.complete, rep.notes
    assert sorted(cp.type for cp in rep.critical_points) == ["minimum"] + ["saddle"] * 3
    assert all(cp.certified and cp.revalidated for cp in rep.critical_points)
    assert rep.at_goal() is not None and rep.at_goal().type == "minimum"
    assert rep.index_sum == rep.boundary_winding == -2
    assert [cp.index for cp in rep.critical_points if cp.type == "saddle"] == [-1] * 3
    assert any("scale-free polynomial map" in n for n in rep.notes)
    assert_one_saddle_behind_each_obstacle(rep, 3)
