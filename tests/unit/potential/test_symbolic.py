"""The SymPy potentials: which bodies repel, eq. (2) term by term, surface distance, the joint
potential's pair terms, and the C1-but-not-C2 switch at rho = rho0.

Every check here is exact: points are built from rationals so that rho is rational, and the
expected values are written out from the paper's formula, not taken from the package.
"""

import collections
import copy
import dataclasses
import tomllib
from importlib import resources

import pytest
import sympy as sp

from apfcheck.errors import InvalidArgument
from apfcheck.potential import (
    JointPotentialModel,
    PotentialModel,
    exact,
    repulsive_term,
    static_repellers,
)
from apfcheck.scenario import load_scenario, parse

R = sp.Rational
# A rational unit vector: along it, the centre distance of c + t*U is exactly t.
U = (R(3, 5), R(4, 5))


@pytest.fixture(scope="module")
def models():
    return {name: PotentialModel.from_scenario(load_scenario(name))
            for name in ("paper", "paper-code")}


def surface_scenario(name):
    """The preset with ``potential.distance = "surface"``, through the validating parser."""
    text = resources.files("apfcheck.scenario").joinpath(f"presets/{name}.toml").read_text(
        encoding="utf-8")
    doc = copy.deepcopy(tomllib.loads(text))
    doc["potential"]["distance"] = "surface"
    return parse(doc)


def on_ray(center, t, direction=U):
    """Exact point ``center + t * direction``; its centre distance is ``t``."""
    return (exact(center[0]) + t * direction[0], exact(center[1]) + t * direction[1])


def eq2(rho, *, k_rep, rho0):
    """Eq. (2) of the paper, written out again for the tests."""
    return k_rep / 2 * (1 / rho - 1 / rho0) ** 2 if rho <= rho0 else 0


# ---------------------------------------------------------------- which bodies repel

def test_paper_repels_from_its_two_trees_only(models):
    m = models["paper"]
    s = load_scenario("paper")
    assert [r.kind for r in m.repellers] == ["tree", "tree"]
    assert [r.center for r in m.repellers] == [t.center for t in s.trees]
    assert all(r.rho0 == 0.2 and r.offset == 0.0 for r in m.repellers)
    assert len(m.repulsive_terms) == 2


def test_paper_code_repels_from_trees_and_from_each_fire_twice(models):
    m = models["paper-code"]
    s = load_scenario("paper-code")
    assert len(m.repellers) == 3 + 3 * 2 == 9
    assert collections.Counter(r.kind for r in m.repellers) == {"tree": 3, "fire": 6}
    trees = [r for r in m.repellers if r.kind == "tree"]
    assert [r.center for r in trees] == [t.center for t in s.trees]
    assert all(r.rho0 == 0.2 for r in trees)
    fires = sorted((r.index, r.rho0, r.center) for r in m.repellers if r.kind == "fire")
    assert fires == sorted((i, rho0, f.center) for i, f in enumerate(s.fires)
                           for rho0 in (0.2, 0.21))
    assert all(r.offset == 0.0 for r in m.repellers)
    assert len(m.repulsive_terms) == 9


def test_fires_stop_repelling_when_fires_repel_is_off():
    s = load_scenario("paper-code")
    quiet = dataclasses.replace(s, potential=dataclasses.replace(s.potential, fires_repel=False))
    assert [r.kind for r in static_repellers(quiet)] == ["tree"] * 3


def test_repeller_labels_are_readable(models):
    labels = [r.label for r in models["paper-code"].repellers]
    assert labels[:3] == ["tree 1", "tree 2", "tree 3"]
    assert "fire 3 (rho0=0.21)" in labels


def test_parked_robots_repel_when_robots_repel():
    s = load_scenario("paper")
    parked = [(0.5, 0.5), (-0.5, 0.25)]
    m = PotentialModel.from_scenario(s, parked=parked)
    assert [r.kind for r in m.repellers] == ["tree", "tree", "parked", "parked"]
    assert [r.center for r in m.repellers[2:]] == parked
    assert all(r.rho0 == s.potential.rho0 and r.offset == 0.0 for r in m.repellers[2:])
    # Next to a parked robot, U gains exactly that robot's eq. (2) term.
    x, y, gx, gy = m.symbols
    point = on_ray((0.5, 0.5), R(1, 10))
    sub = {x: point[0], y: point[1], gx: 0, gy: 0}
    plain = PotentialModel.from_scenario(s)
    extra = m.expr.subs(sub) - plain.expr.subs(sub)
    assert sp.simplify(extra - eq2(R(1, 10), k_rep=R(3, 10), rho0=R(1, 5))) == 0


def test_parked_robots_do_not_repel_in_paper_code():
    s = load_scenario("paper-code")
    m = PotentialModel.from_scenario(s, parked=[(0.5, 0.5)])
    assert len(m.repellers) == 9
    assert all(r.kind != "parked" for r in m.repellers)


def test_parked_robots_use_the_body_gap_in_surface_mode():
    s = surface_scenario("paper")
    (rep,) = [r for r in static_repellers(s, parked=[(0.5, 0.5)]) if r.kind == "parked"]
    assert rep.offset == pytest.approx(2 * s.robots.radius)


def test_malformed_parked_position_is_rejected():
    with pytest.raises(InvalidArgument, match=r"parked\[1\]"):
        static_repellers(load_scenario("paper"), parked=[(0.5, 0.5), (0.1, 0.2, 0.3)])


# ---------------------------------------------------------------- eq. (2), exactly

def test_scenario_numbers_enter_as_exact_rationals(models):
    for m in models.values():
        assert m.expr.atoms(sp.Float) == set()
        assert m.k_att == 1 and m.k_rep == R(3, 10)
    assert exact(0.1) == R(1, 10)
    assert exact(0.100368) == R(100368, 10**6)
    assert exact("0.21") == R(21, 100)


def test_repulsive_term_is_eq2_for_a_symbolic_distance():
    rho = sp.Symbol("rho", positive=True)
    k, rho0 = R(3, 10), R(1, 5)
    term = repulsive_term(rho, k_rep=k, rho0=rho0)
    for value in (R(1, 100), R(1, 10), R(199, 1000), rho0, R(201, 1000), R(1, 2), 10):
        assert term.subs(rho, value) == eq2(value, k_rep=k, rho0=rho0)


@pytest.mark.parametrize("name", ["paper", "paper-code"])
def test_each_term_is_eq2_inside_rho0_and_zero_outside(models, name):
    m = models[name]
    x, y, _, _ = m.symbols
    for rep, term in zip(m.repellers, m.repulsive_terms, strict=True):
        assert term.free_symbols <= {x, y}  # the goal never enters a repulsive term
        rho0 = exact(rep.rho0)
        for t in (rho0 / 10, rho0 / 2, rho0 - R(1, 10**9), rho0, rho0 + R(1, 10**9),
                  rho0 + R(1, 100), 2 * rho0):
            px, py = on_ray(rep.center, t)
            assert m.rho(rep).subs({x: px, y: py}) == t
            assert term.subs({x: px, y: py}) == eq2(t, k_rep=m.k_rep, rho0=rho0), (rep, t)


@pytest.mark.parametrize("name", ["paper", "paper-code"])
def test_total_is_attraction_plus_every_term(models, name):
    m = models[name]
    x, y, gx, gy = m.symbols
    point, goal = (R(3, 10), R(-1, 20)), (R(-1, 2), R(7, 10))
    sub = dict(zip((x, y, gx, gy), (*point, *goal), strict=True))
    attraction = m.k_att / 2 * ((point[0] - goal[0]) ** 2 + (point[1] - goal[1]) ** 2)
    assert m.attractive.subs(sub) == attraction
    total = attraction + sum(t.subs(sub) for t in m.repulsive_terms)
    assert sp.simplify(m.expr.subs(sub) - total) == 0


def test_far_from_every_body_only_attraction_is_left(models):
    # (0.9, 0.9) is more than rho0 from every tree and (in paper-code) every fire.
    for m in models.values():
        assert m.value_at((0.9, 0.9), goal=(0.0, 0.0)) == R(81, 100)
        assert list(m.gradient_at((0.9, 0.9), goal=(0.5, 0.0))) == [R(2, 5), R(9, 10)]


# ---------------------------------------------------------------- distance = "surface"

@pytest.mark.parametrize("name", ["paper", "paper-code"])
def test_surface_distance_moves_the_pole_to_contact(name):
    parsed = surface_scenario(name)
    base = load_scenario(name)
    replaced = dataclasses.replace(base, potential=dataclasses.replace(base.potential,
                                                                       distance="surface"))
    assert static_repellers(parsed) == static_repellers(replaced)
    m = PotentialModel.from_scenario(parsed)
    x, y, _, _ = m.symbols
    r_robot = exact(parsed.robots.radius)
    k = m.k_rep
    for rep, term in zip(m.repellers, m.repulsive_terms, strict=True):
        rho0 = exact(rep.rho0)
        if rep.kind == "tree":
            # The gap between the two bodies: centre distance minus both radii.
            contact = exact(parsed.trees[rep.index].radius) + r_robot
        else:
            contact = 0  # fires have no body
        assert rep.offset == pytest.approx(float(contact), abs=1e-15)
        assert rep.pole_radius == rep.offset
        # Points are placed from the decimals, so rho is exactly the body gap only if the
        # model sums the radii exactly too.
        for gap in (R(1, 1000), R(1, 20), rho0, rho0 + R(1, 100)):
            px, py = on_ray(rep.center, contact + gap)
            assert sp.simplify(m.rho(rep).subs({x: px, y: py}) - gap) == 0
            assert term.subs({x: px, y: py}) == eq2(gap, k_rep=k, rho0=rho0)
        if contact:
            # At contact the term blows up; in centre mode the same point is a finite value.
            px, py = on_ray(rep.center, contact)
            assert term.subs({x: px, y: py}).is_finite is False
            centre = PotentialModel.from_scenario(base)
            i = m.repellers.index(rep)
            assert centre.repulsive_terms[i].subs({x: px, y: py}).is_finite


def test_surface_offset_is_the_exact_sum_of_the_radii():
    # Regression: the radii were once added as floats, 0.05 + 0.055 = 0.10500000000000001,
    # which put the exact pole 1e-17 off body contact.
    s = surface_scenario("paper")
    m = PotentialModel.from_scenario(s)
    x, y, _, _ = m.symbols
    contact = exact(s.trees[0].radius) + exact(s.robots.radius)
    assert contact == R(21, 200)
    px, py = on_ray(s.trees[0].center, contact)
    # At body contact rho must be exactly 0 and U_rep infinite.
    assert m.rho(m.repellers[0]).subs({x: px, y: py}) == 0


# ---------------------------------------------------------------- the joint potential

def test_two_robots_have_exactly_one_pair_term():
    jm = JointPotentialModel.from_scenario(load_scenario("paper"), n_robots=2)
    assert len(jm.positions) == 4 and len(jm.goals) == 4
    assert len(jm.pair_terms) == 1
    x0, y0, x1, y1 = jm.positions
    assert jm.pair_terms[0].free_symbols == {x0, y0, x1, y1}


@pytest.mark.parametrize("n", [1, 3, 5])
def test_every_unordered_pair_enters_once(n):
    jm = JointPotentialModel.from_scenario(load_scenario("paper"), n_robots=n)
    assert len(jm.pair_terms) == n * (n - 1) // 2


def test_joint_defaults_to_the_team_size():
    assert JointPotentialModel.from_scenario(load_scenario("paper")).n_robots == 5


@pytest.mark.parametrize("n", [0, -1, 2.0])
def test_joint_rejects_a_bad_robot_count(n):
    with pytest.raises(InvalidArgument, match="n_robots"):
        JointPotentialModel.from_scenario(load_scenario("paper"), n_robots=n)


def test_joint_gradient_is_single_gradient_plus_pair_force():
    s = load_scenario("paper")
    jm = JointPotentialModel.from_scenario(s, n_robots=2)
    m = jm.single
    x, y, gx, gy = m.symbols
    k, rho0 = exact(s.potential.k_rep), exact(s.potential.rho0)
    d = R(1, 10)  # robot-robot distance, inside rho0
    q0 = (exact(0.15), exact(-0.06))
    q1 = (q0[0] + d * U[0], q0[1] + d * U[1])
    g0, g1 = (R(1, 2), R(1, 2)), (R(-1, 2), R(0))
    sub = dict(zip(jm.positions, (*q0, *q1), strict=True))
    sub.update(zip(jm.goals, (*g0, *g1), strict=True))
    joint = jm.gradient.subs(sub)
    single0 = m.gradient.subs({x: q0[0], y: q0[1], gx: g0[0], gy: g0[1]})
    single1 = m.gradient.subs({x: q1[0], y: q1[1], gx: g1[0], gy: g1[1]})
    # d/dq0 of k/2 (1/rho - 1/rho0)^2 with rho = |q0 - q1|, written out by hand.
    outward = sp.Matrix([q0[0] - q1[0], q0[1] - q1[1]]) / d
    pair = -k * (1 / d - 1 / rho0) / d**2 * outward
    assert pair.norm() != 0
    assert sp.simplify(joint[0:2, 0] - (single0 + pair)) == sp.zeros(2, 1)
    # Action and reaction: robot 1 feels the opposite pair force.
    assert sp.simplify(joint[2:4, 0] - (single1 - pair)) == sp.zeros(2, 1)


def test_joint_value_is_the_sum_of_single_values_and_pair_terms():
    s = load_scenario("paper")
    jm = JointPotentialModel.from_scenario(s, n_robots=3)
    m = jm.single
    q = [(R(1, 5), R(2, 5)), (R(1, 5) + R(3, 50), R(2, 5) + R(4, 50)), (R(-4, 5), R(-3, 5))]
    g = [(R(0), R(0)), (R(1, 2), R(-1, 2)), (R(9, 10), R(-9, 10))]
    sub = dict(zip(jm.positions, [c for p in q for c in p], strict=True))
    sub.update(zip(jm.goals, [c for p in g for c in p], strict=True))
    singles = sum(m.value_at(qi, goal=gi) for qi, gi in zip(q, g, strict=True))
    # Only robots 0 and 1 are within rho0 of each other, at distance 1/10.
    pairs = eq2(R(1, 10), k_rep=m.k_rep, rho0=R(1, 5))
    assert sp.simplify(jm.expr.subs(sub) - singles - pairs) == 0


def test_paper_code_joint_potential_has_no_pair_terms():
    jm = JointPotentialModel.from_scenario(load_scenario("paper-code"), n_robots=3)
    assert jm.pair_terms == ()
    others = set(jm.positions[2:])
    # Without pair terms the robots decouple: robot 0's gradient ignores the others.
    assert jm.gradient[0].free_symbols & set(jm.positions) == {jm.positions[0], jm.positions[1]}
    assert not jm.gradient[0].free_symbols & others


def test_surface_pair_term_uses_the_body_gap():
    s = surface_scenario("paper")
    jm = JointPotentialModel.from_scenario(s, n_robots=2)
    assert jm.pair_offset == 2 * exact(s.robots.radius)
    gap = R(1, 20)
    q0 = (R(0), R(1, 2))
    q1 = (q0[0] + (jm.pair_offset + gap) * U[0], q0[1] + (jm.pair_offset + gap) * U[1])
    sub = dict(zip(jm.positions, (*q0, *q1), strict=True))
    assert jm.pair_terms[0].subs(sub) == eq2(gap, k_rep=jm.single.k_rep, rho0=jm.pair_rho0)


# ---------------------------------------------------------------- the switch at rho = rho0

def one_sided(expr, t, t0, side):
    """``expr`` as seen just left (side=-1) or right (side=+1) of ``t = t0``, at ``t0``.

    Each Piecewise is replaced by the branch that is active on that side, which is analytic at
    ``t0``, so its value there is the one-sided limit. (``sympy.limit`` is not used: on these
    Piecewise expressions it returns the right-hand value for both sides.)
    """
    probe = t0 + side * R(1, 10**12)

    def active_branch(*pairs):
        for value, cond in pairs:
            if cond is sp.true or bool(cond.subs(t, probe)):
                return value
        raise AssertionError(f"no branch of {pairs} holds at t={probe}")

    return expr.replace(sp.Piecewise, active_branch).subs(t, t0)


def switching_rays(name):
    """(model, repeller, direction) for every tree, and in paper-code every fire circle."""
    m = PotentialModel.from_scenario(load_scenario(name))
    picks = [r for r in m.repellers if r.kind == "tree"]
    picks += [r for r in m.repellers if r.kind == "fire" and r.index == 1]
    directions = [U, (R(-4, 5), R(3, 5)), (R(5, 13), R(-12, 13))]
    return [(m, rep, directions[i % len(directions)]) for i, rep in enumerate(picks)]


RAYS = [pytest.param(name, i, id=f"{name}-{i}")
        for name, count in (("paper", 2), ("paper-code", 5)) for i in range(count)]


@pytest.fixture(scope="module")
def rays():
    return {name: switching_rays(name) for name in ("paper", "paper-code")}


@pytest.mark.parametrize(("name", "i"), RAYS)
def test_potential_is_c1_but_not_c2_across_rho0(rays, name, i):
    m, rep, direction = rays[name][i]
    x, y, gx, gy = m.symbols
    t = sp.Symbol("t", positive=True)
    px, py = on_ray(rep.center, t, direction)
    ray = {x: px, y: py, gx: R(1, 2), gy: R(-1, 3)}
    rho0, k = exact(rep.rho0), m.k_rep

    along = m.expr.subs(ray)
    for order, jump in ((0, 0), (1, 0), (2, k / rho0**4)):
        derivative = sp.diff(along, t, order)
        left, right = one_sided(derivative, t, rho0, -1), one_sided(derivative, t, rho0, +1)
        assert sp.simplify(left - right - jump) == 0, (rep, order)

    # The full gradient is continuous; the Hessian jumps by (k / rho0^4) u u^T, purely radial.
    gradient = m.gradient.subs(ray)
    for component in gradient:
        assert sp.simplify(one_sided(component, t, rho0, -1)
                           - one_sided(component, t, rho0, +1)) == 0
    hessian = m.hessian.subs(ray)
    u = sp.Matrix(direction)
    jump = (hessian.applyfunc(lambda e: one_sided(e, t, rho0, -1))
            - hessian.applyfunc(lambda e: one_sided(e, t, rho0, +1)))
    assert sp.simplify(jump - k / rho0**4 * u * u.T) == sp.zeros(2, 2)


def test_switch_radius_is_where_the_term_starts(models):
    # Just inside rho0 the term is positive, at rho0 and beyond it is exactly zero.
    m = models["paper"]
    x, y, _, _ = m.symbols
    rep, term = m.repellers[0], m.repulsive_terms[0]
    inside = on_ray(rep.center, exact(rep.rho0) - R(1, 10**12))
    at = on_ray(rep.center, exact(rep.rho0))
    assert term.subs(dict(zip((x, y), inside, strict=True))) > 0
    assert term.subs(dict(zip((x, y), at, strict=True))) == 0


# ---------------------------------------------------------------- exactness of value_at

def test_value_at_is_exact(models):
    # Regression: value_at and gradient_at once passed their result through sympy.nsimplify,
    # which snaps a number to a simple one within 1e-15 (0.53 + 1e-16 became 53/100).
    m = models["paper"]
    x, y, gx, gy = m.symbols
    point, goal = (0.5000000000000001, 0.9), (0.0, 0.0)
    expected = (exact(point[0]) ** 2 + exact(point[1]) ** 2) / 2
    sub = dict(zip((x, y, gx, gy), map(exact, (*point, *goal)), strict=True))
    assert m.expr.subs(sub) == expected  # the expression itself is right
    assert m.value_at(point, goal=goal) == expected
    assert list(m.gradient_at(point, goal=(0.0, 0.3))) == [exact(point[0]), R(3, 5)]


def test_sympy_inputs_are_used_as_given(models):
    # Regression: SymPy-valued inputs once went through nsimplify, so 1/5 - 1e-20 became 1/5.
    m = models["paper"]
    x, y, gx, gy = m.symbols
    nudged = R(1, 5) - R(1, 10**20)
    sub = m.substitutions((nudged, sp.sqrt(2) / 10 + R(1, 10**16)), (R(1, 3), 0))
    assert sub[x] == nudged
    assert sub[y] == sp.sqrt(2) / 10 + R(1, 10**16)
    assert (sub[gx], sub[gy]) == (R(1, 3), 0)
