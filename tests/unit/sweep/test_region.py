"""Certified parameter pavings on cases with a known answer."""

from apfcheck.scenario import parse
from apfcheck.sweep.region import pave


def test_single_tree_has_no_false_minimum_for_a_whole_k_rep_interval():
    # One point obstacle in a quadratic bowl: one saddle behind it, never a minimum.
    s = parse({"name": "one-tree", "trees": [{"center": [0.0, 0.0], "radius": 0.05}],
               "robots": {"count": 1, "battery": [80]}, "dock": {"center": [0.8, 0.0]}})
    p = pave(s, {"k_rep": (0.155, 0.3)}, depth=0, refute=False)
    assert [b.status for b in p.boxes] == ["proved"]
    assert p.area_fraction("proved") == 1.0


def test_repelling_goal_gives_a_ring_of_minima_outside_the_goal_ball():
    # The goal is a fire that repels (rho0 0.2, radius 0.05): U has a circle of minima
    # around it well outside its 0.05 ball, for every k_rep in the box.
    s = parse({"name": "ring",
               "fires": [{"center": [0.0, 0.0], "radius": 0.05, "intensity": 1.0}],
               "potential": {"fires_repel": True, "fire_rho0": [0.2]},
               "robots": {"count": 1, "battery": [80]}, "dock": {"center": [0.8, 0.0]}})
    p = pave(s, {"k_rep": (0.1, 0.3)}, depth=0, goals=["fire:1"])
    (box,) = p.boxes
    assert box.status == "refuted" and box.witness["type"] == "ring"
    assert 0.1 <= box.witness_params["k_rep"] <= 0.3
    # Without the refutation step the same box is undecided, never proved.
    assert pave(s, {"k_rep": (0.1, 0.3)}, depth=0, goals=["fire:1"],
                refute=False).boxes[0].status == "undecided"


# --- the region certifies the scenario's own potential -------------------------

import dataclasses  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from apfcheck.equilibria._codac import codac, interval_rounding  # noqa: E402
from apfcheck.errors import InvalidArgument  # noqa: E402
from apfcheck.potential import PotentialModel  # noqa: E402
from apfcheck.sweep.region import certify_box, region_model  # noqa: E402

ONE_TREE = {"name": "one-tree", "trees": [{"center": [0.0, 0.0], "radius": 0.05}],
            "robots": {"count": 1, "battery": [80]}, "dock": {"center": [0.8, 0.0]}}
FAMILIES = {
    "ge-cui": {"repulsive": "ge-cui", "n": 2},
    "exponential": {"repulsive": "exponential", "gain": 0.2, "length": 0.1},
    "expression": {"repulsive": "expression", "expression":
                   "piecewise(k_rep/2*(1/rho - 1/rho0)^2*(1 + 4*d_goal), rho <= rho0, 0)"},
}


def _one_tree(**potential):
    return parse(dict(ONE_TREE, potential=potential))


def _gradient_at(scenario, q, goal):
    return PotentialModel.from_scenario(scenario).numpy.gradient(np.array(q), np.array(goal))


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_enclosure_is_the_scenarios_potential_not_khatibs(family):
    # A tiny box at a point where the family's gradient and Khatib's differ: the region's
    # enclosure holds the family's and excludes Khatib's (main enclosed Khatib for all).
    s = _one_tree(**FAMILIES[family])
    khatib = dataclasses.replace(s, potential=dataclasses.replace(
        s.potential, repulsive="khatib"))
    q, goal, h = (0.12, 0.05), (0.8, 0.0), 1e-7
    own, other = _gradient_at(s, q, goal), _gradient_at(khatib, q, goal)
    assert np.abs(own - other).max() > 0.1
    m = region_model(s, ("k_att",))
    with interval_rounding():
        X, Y = codac.Interval(q[0], q[0] + h), codac.Interval(q[1], q[1] + h)
        g = m.gradient(X, Y, goal, m.param_box({"k_att": (1.0, 1.0 + 1e-9)}))
        assert all(g[i].contains(float(own[i])) for i in range(2))
        assert not all(g[i].contains(float(other[i])) for i in range(2))


def test_goal_aware_repulsion_is_proved_where_khatib_has_a_false_minimum():
    # The dock sits inside the tree's influence: Khatib's repulsion pushes the minimum out of
    # the dock's ball (a certified false minimum), Ge-Cui's vanishes at the goal.
    near = dict(ONE_TREE, dock={"center": [0.17, 0.0], "radius": 0.02})
    khatib = pave(parse(near), {"k_rep": (0.2, 0.3)}, depth=0)
    assert [b.status for b in khatib.boxes] == ["refuted"]
    assert khatib.boxes[0].witness["type"] == "minimum"
    ge_cui = pave(parse(dict(near, potential={"repulsive": "ge-cui", "n": 2})),
                  {"k_rep": (0.2, 0.3)}, depth=0, refute=False)
    assert [b.status for b in ge_cui.boxes] == ["proved"]


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_every_additive_family_gets_its_pole_disc_and_a_proof(family):
    param = "k_att" if family == "exponential" else "k_rep"
    p = pave(_one_tree(**FAMILIES[family]), {param: (0.5, 0.6) if param == "k_att"
                                             else (0.155, 0.3)}, depth=0, refute=False)
    assert [b.status for b in p.boxes] == ["proved"]
    assert "1 pole discs" in p.boxes[0].detail


def test_swept_rho0_encloses_as_tightly_as_the_radial_form():
    # The rho0 cut and the rho = u rho0 form keep phi' <= 0 inside the influence disc: the
    # search settles (or fails) after as few boxes as main's hand-written radial bounds did.
    proved, _, n = certify_box(parse(ONE_TREE), (0.8, 0.0), {"rho0": (0.15, 0.2)},
                               goal_radius=0.1)
    assert not proved and n <= 120


@pytest.mark.parametrize(("potential", "param", "needle"), [
    ({"repulsive": "exponential", "gain": 0.2, "length": 0.1}, "k_rep",
     "param k_rep: the potential of scenario 'one-tree' does not depend on potential.k_rep"),
    ({"repulsive": "navigation-function", "kappa": 2}, "rho0",
     "param rho0: potential.repulsive = 'navigation-function' does not use potential.rho0"),
    ({}, "kappa", "param kappa: potential.repulsive = 'khatib' has no kappa"),
])
def test_a_parameter_the_potential_does_not_use_is_refused(potential, param, needle):
    with pytest.raises(InvalidArgument, match=needle):
        pave(_one_tree(**potential), {param: (1.0, 2.0)}, depth=0)


def test_no_pole_rule_leaves_the_box_unproved():
    # A repulsion with an essential singularity at the pole: no power of rho tames it, so the
    # disc is not proved and neither is the box (never a false proof).
    s = _one_tree(repulsive="expression",
                  expression="piecewise(k_rep*exp(-1/rho)/rho^12, rho <= rho0, 0)")
    p = pave(s, {"k_rep": (0.1, 0.2)}, depth=0, refute=False)
    assert [b.status for b in p.boxes] == ["undecided"]
    assert "no pole rule" in p.boxes[0].detail


def test_navigation_function_varies_kappa():
    s = _one_tree(repulsive="navigation-function", kappa=2)
    p = pave(s, {"kappa": (2.0, 3.0)}, depth=0, refute=False)
    assert [b.status for b in p.boxes] == ["proved"]
    with pytest.raises(InvalidArgument, match="domain kappa: expected 1 <= LO"):
        pave(s, {"kappa": (0.5, 3.0)}, depth=0)


def test_the_arena_paving_reads_its_box_budget_from_the_settings():
    from apfcheck.settings import get_profile

    quick = get_profile("quick")
    assert quick.region_max_boxes == 20_000
    s = parse(ONE_TREE)
    assert pave(s, {"k_rep": (0.155, 0.3)}, depth=0, refute=False,
                settings=quick).boxes[0].status == "proved"
    (box,) = pave(s, {"k_rep": (0.155, 0.3)}, depth=0, refute=False,
                  settings=quick.replace(region_max_boxes=5)).boxes
    assert box.status == "undecided"
    assert "arena box budget region_max_boxes=5 exhausted" in box.detail
