"""The checker's own arithmetic encloses the truth: exact rationals for + - * / and the
squares, apfcheck's compiled potential for U, its gradient and its Hessian."""

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from apfcheck import checker
from apfcheck.checker import Invalid, Iv, Potential
from apfcheck.potential import PotentialModel
from apfcheck.scenario import derive, load_scenario

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)


def interval(draw_a, draw_b):
    return Iv(min(draw_a, draw_b), max(draw_a, draw_b))


@given(finite, finite, finite, finite, st.floats(0, 1), st.floats(0, 1))
def test_every_operation_encloses_the_exact_result(a, b, c, d, s, t):
    x, y = interval(a, b), interval(c, d)
    # Points of each interval, as exact rationals.
    px = Fraction(x.lo) + (Fraction(x.hi) - Fraction(x.lo)) * Fraction(s)
    py = Fraction(y.lo) + (Fraction(y.hi) - Fraction(y.lo)) * Fraction(t)
    for got, exact in ((x + y, px + py), (x - y, px - py), (x * y, px * py),
                       (x.sqr(), px * px)):
        assert Fraction(got.lo) <= exact <= Fraction(got.hi)
    if not y.lo <= 0.0 <= y.hi:
        q = x / y
        assert Fraction(q.lo) <= px / py <= Fraction(q.hi)
    if px >= 0:
        r = x.sqrt()
        assert Fraction(r.lo) ** 2 <= px <= Fraction(r.hi) ** 2


def test_a_decimal_is_enclosed_exactly():
    tenth = Iv.exact(Fraction(1, 10))
    assert Fraction(tenth.lo) < Fraction(1, 10) < Fraction(tenth.hi)
    assert Iv.exact(Fraction(1, 2)).lo == Iv.exact(Fraction(1, 2)).hi == 0.5


def test_division_by_an_interval_holding_zero_is_refused():
    with pytest.raises(Invalid, match="contains 0"):
        Iv(1.0) / Iv(-1.0, 1.0)


def _scenarios():
    paper = load_scenario("paper")
    yield "paper", paper
    yield "paper-code", load_scenario("paper-code")
    yield "surface", derive(paper, {"potential.distance": "surface"})
    yield "ge-cui", derive(paper, {"potential.repulsive": "ge-cui", "potential.n": 2})
    yield "exponential", derive(paper, {"potential.repulsive": "exponential",
                                        "potential.gain": 0.05, "potential.length": 0.1})
    yield "quadratic-conic", derive(paper, {"potential.attractive": "quadratic-conic",
                                            "potential.switch_distance": 0.3,
                                            "potential.fires_repel": True})


def _checker_potential(scenario, goal):
    import tomllib

    from apfcheck.scenario import dumps_scenario

    doc = tomllib.loads(dumps_scenario(scenario), parse_float=Fraction)
    return Potential(doc, tuple(Fraction(repr(g)) for g in goal))


@pytest.mark.parametrize("name,scenario", list(_scenarios()), ids=lambda v: v
                         if isinstance(v, str) else "")
def test_the_rebuilt_potential_encloses_apfcheck_s_field(name, scenario):
    # Boxes all over the arena; where both define U, every sampled point's value, gradient
    # and Hessian (apfcheck's compiled SymPy model) lie in the checker's box enclosure.
    goal = tuple(scenario.dock.center)
    u = _checker_potential(scenario, goal)
    field = PotentialModel.from_scenario(scenario).numpy
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(60):
        lo = rng.uniform(-1.0, 0.9, 2)
        width = rng.choice([0.1, 0.01, 1e-4])
        try:
            jet = u.jet(Iv(lo[0], lo[0] + width), Iv(lo[1], lo[1] + width))
        except Invalid:
            continue  # a pole in the box: the checker refuses rather than guesses
        pts = lo + width * rng.uniform(0, 1, (20, 2))
        value, grad = field.value(pts, goal), field.gradient(pts, goal)
        hess = field.hessian(pts, goal)
        for k in range(len(pts)):
            assert jet.v.lo - 1e-10 * (1 + abs(value[k])) <= value[k] \
                <= jet.v.hi + 1e-10 * (1 + abs(value[k]))
            # apfcheck's float evaluation rounds too: a relative slack of 1e-10.
            for enc, exact in zip((*jet.d, *jet.h), (*grad[k], hess[k][0][0], hess[k][0][1],
                                                     hess[k][1][1]), strict=True):
                slack = 1e-10 * (1.0 + abs(exact))
                assert enc.lo - slack <= exact <= enc.hi + slack
        checked += 1
    assert checked > 30, "too few boxes off the poles to say anything"


def test_the_checker_imports_only_the_standard_library():
    import ast
    from pathlib import Path

    tree = ast.parse(Path(checker.__file__).read_text(encoding="utf-8"))
    names = {alias.name.split(".")[0] for node in ast.walk(tree)
             if isinstance(node, ast.Import) for alias in node.names}
    names |= {node.module.split(".")[0] for node in ast.walk(tree)
              if isinstance(node, ast.ImportFrom) and node.module}
    assert names <= {"__future__", "hashlib", "json", "math", "sys", "tomllib", "fractions"}


@pytest.mark.parametrize("name", ["paper", "paper-code", "surface", "ge-cui"])
def test_a_pole_leaf_holds_where_apfcheck_s_field_falls_outward(name):
    # Every box the pole test passes: at sampled points off the pole, U falls along the ray
    # out of the pole by apfcheck's own gradient, so no critical point hides there.
    scenario = dict(_scenarios())[name]
    goal = tuple(scenario.dock.center)
    u = _checker_potential(scenario, goal)
    field = PotentialModel.from_scenario(scenario).numpy
    rng = np.random.default_rng(11)
    passed = 0
    for index, ((cx, cy), _, offset) in enumerate(u.repellers):
        for _ in range(15):
            half = rng.choice([0.002, 0.01, 0.03]) + float(offset)
            x0, y0 = (float(c) - half * rng.uniform(0.2, 1.8) for c in (cx, cy))
            box = [(Fraction(v), Fraction(v + 2 * half)) for v in (x0, y0)]
            try:
                checker.check_pole(u, box, index)
            except Invalid:
                continue
            pts = np.column_stack([rng.uniform(x0, x0 + 2 * half, 200),
                                   rng.uniform(y0, y0 + 2 * half, 200)])
            r = np.hypot(pts[:, 0] - float(cx), pts[:, 1] - float(cy))
            pts = pts[r > float(offset) + 1e-9]
            grad = field.gradient(pts, goal)
            radial = (pts[:, 0] - float(cx)) * grad[:, 0] + (pts[:, 1] - float(cy)) * grad[:, 1]
            assert (radial < 0).all(), (name, index, box)
            passed += 1
    assert passed >= 5
