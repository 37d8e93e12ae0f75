"""Known APF traps the certified enumeration must find, checked against 1-D balances solved
independently (scipy brentq on eq. (2) written out by hand)."""

import tomllib

import numpy as np
import pytest
from scipy.optimize import brentq

from apfcheck.equilibria import find_critical_points
from apfcheck.equilibria.basins import basins
from apfcheck.equilibria.joint import joint_equilibria
from apfcheck.scenario import dumps_scenario, load_scenario, parse

K_REP, RHO0 = 0.3, 0.2


def _scenario(trees, *, distance="center", name="trap"):
    doc = tomllib.loads(dumps_scenario(load_scenario("paper")))
    doc["name"] = name
    doc["trees"] = [{"center": list(c), "radius": 0.05} for c in trees]
    doc["potential"]["distance"] = distance
    return parse(doc)


def _dphi(rho):
    return -K_REP * (1 / rho - 1 / RHO0) / rho**2


@pytest.mark.parametrize("distance", ["center", "surface"])
def test_goal_directly_behind_an_obstacle_gives_a_saddle(distance):
    s = _scenario([(0.0, 0.0)], distance=distance)
    off = 0.105 if distance == "surface" else 0.0
    rep = find_critical_points(s, (0.6, 0.0))
    assert rep.complete and rep.index_sum == rep.boundary_winding == 0
    saddles = [cp for cp in rep.critical_points if cp.type == "saddle"]
    assert len(saddles) == 1 and saddles[0].certified and saddles[0].revalidated
    # On the ray behind the tree, x = -(off + rho): attraction (x - 0.6) balances -phi'(rho).
    rho = brentq(lambda r: (-(off + r) - 0.6) - _dphi(r), 1e-3, RHO0 - 1e-12)
    assert saddles[0].point == pytest.approx((-(off + rho), 0.0), abs=1e-6)


def test_two_overlapping_influence_zones_make_a_false_minimum():
    s = _scenario([(-0.360571, 0.275185), (-0.185595, 0.275204)])
    goal = (0.0, -0.5)
    rep = find_critical_points(s, goal)
    assert rep.complete and rep.index_sum == rep.boundary_winding
    false_minima = [cp for cp in rep.others() if cp.type == "minimum"]
    assert len(false_minima) == 1 and false_minima[0].revalidated
    m = false_minima[0]
    assert m.point[1] > 0.3  # behind the pair, seen from the goal
    flow = basins(s, goal, n=15, report=rep)
    i = rep.critical_points.index(m)
    assert flow.fractions[i] > 0  # a set of starts of positive measure is trapped


def test_goal_within_rho0_of_a_repeller_moves_the_minimum_off_the_goal():
    s = _scenario([(0.0, 0.0)])
    goal = (0.1, 0.0)
    rep = find_critical_points(s, goal)
    assert rep.complete and rep.at_goal() is None
    minima = [cp for cp in rep.critical_points if cp.type == "minimum"]
    assert len(minima) == 1
    x = brentq(lambda r: (r - 0.1) + _dphi(r), 0.1, RHO0 - 1e-12)
    assert minima[0].point == pytest.approx((x, 0.0), abs=1e-6)


def test_two_robots_sharing_a_goal_have_a_symmetric_equilibrium():
    s = _scenario([])
    goal = (0.2, 0.3)
    eqs = joint_equilibria(s, [goal, goal], n_starts=4, seed=5)
    d = brentq(lambda t: 0.5 * t + _dphi(t), 0.05, RHO0 - 1e-12)
    for e in eqs:
        p = np.array(e.positions)
        assert np.linalg.norm(p[0] - p[1]) == pytest.approx(d, abs=1e-6)
        assert np.allclose(p.mean(axis=0), goal, atol=1e-6)
        assert e.revalidated and not e.certified


def test_repelling_goal_fire_has_a_ring_of_minima_not_a_point():
    s = load_scenario("paper-code")
    rep = find_critical_points(s, (0.0, -0.5))
    rings = [cp for cp in rep.critical_points if cp.ring is not None]
    assert len(rings) == 1 and rep.at_goal() is None
    # U'(r) = r + phi'_0.2(r) + phi'_0.21(r) = 0 around the fire, each term only inside
    # its own radius.
    def radial(r):
        return r + sum(-K_REP * (1 / r - 1 / r0) / r**2 for r0 in (0.2, 0.21) if r < r0)
    r = brentq(radial, 0.05, 0.21 - 1e-12)
    assert rings[0].ring.radius == pytest.approx(r, abs=1e-9)
    assert rings[0].ring.radial_type == "minimum" and rings[0].revalidated


def test_goal_ring_cut_by_a_tree_is_an_arc_of_zeros_left_undecided():
    # A repelling goal fire (rings of minima around it, see above) with one tree whose reach
    # cuts the ring over |angle| < ~42 degrees: on the rest of the circle U is still radial,
    # so grad U vanishes on an arc (a continuum). No box on it can be settled; the enumeration
    # must say so and stay incomplete instead of halving the arc down to the width limit.
    doc = tomllib.loads(dumps_scenario(load_scenario("paper-code")))
    doc["name"] = "cut-ring"
    doc["trees"] = [{"center": [0.42, -0.5], "radius": 0.05}]
    doc["potential"]["rho0"] = 0.3
    s = parse(doc)
    rep = find_critical_points(s, (0.0, -0.5))
    assert not rep.complete
    assert not any(cp.ring is not None for cp in rep.critical_points)  # not a whole ring
    note = next(n for n in rep.notes if "arc of degenerate critical points" in n)
    assert rep.stats["arc_boxes"] > 0
    # The arc lies on the free part of the ring's circle: its radius is U'(r) = 0 for the
    # fire's own two terms, and the undecided boxes reach it, away from the tree.
    def radial(r):
        return r + sum(-K_REP * (1 / r - 1 / r0) / r**2 for r0 in (0.2, 0.21) if r < r0)
    r = brentq(radial, 0.05, 0.21 - 1e-12)
    lo, hi = (float(v) for v in note.split("r in [")[1].split("]")[0].split(", "))
    assert lo <= r <= hi
    on_arc = [b for b in rep.undecided
              if min(abs(np.hypot(x, y + 0.5) - r) for x in b[0] for y in b[1]) < 0.02]
    assert on_arc and all(np.hypot((b[0][0] + b[0][1]) / 2 - 0.42, (b[1][0] + b[1][1]) / 2 + 0.5)
                          > 0.3 - 0.02 for b in on_arc)


def test_goal_ring_tangent_to_a_tree_reach_is_reported_not_ground_down():
    # paper-code at k_rep = 0.113, rho0 = 0.287: fire 1's ring of minima (r = 0.20661) lies
    # a hair inside the radial region, whose edge (a tree's reach) is at r = 0.20661 too.
    # Boxes along the ring straddle that edge and hold ring points, so none can be settled;
    # the old paving halved them until its 200,000-box budget ran out (115 s).
    from apfcheck.scenario.io import _to_document
    from apfcheck.sweep.params import point_scenario

    s = point_scenario(_to_document(load_scenario("paper-code")),
                       {"potential.k_rep": 0.113043478261, "potential.rho0": 0.286956521739})
    rep = find_critical_points(s, (-0.8, 0.5))
    rings = [cp for cp in rep.critical_points if cp.ring is not None]
    assert len(rings) == 1 and rings[0].revalidated
    assert not rep.complete
    assert not any("box budget" in n for n in rep.notes)
    assert any("meets another repeller's reach" in n for n in rep.notes)
    assert rep.stats["arc_boxes"] > 0
