"""Hypothesis suite: norms neither overflow nor underflow, and keep their bits where the
plain ``sqrt(x*x + y*y)`` was right."""

import dataclasses
import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from apfcheck.cbf import clip_norm
from apfcheck.numerics import norm2, norm2_pow, norm_from_squares, row_norms
from apfcheck.potential._examples import family_scenario
from apfcheck.scenario import load_scenario
from apfcheck.sim import simulate
from apfcheck.sim.codegen import force_module
from apfcheck.sim.loop import clip_columns

# Any finite double, from subnormals to the largest, either sign.
doubles = st.floats(allow_nan=False, allow_infinity=False)
exponents = st.integers(-300, 300)


@given(doubles, doubles)
def test_norm2_is_the_plain_sum_where_it_is_normal_and_hypot_elsewhere(x, y):
    s = x * x + y * y
    got = norm2(x, y)
    if 2.2250738585072014e-308 <= s <= 1.7976931348623157e308:
        assert got == math.sqrt(s)  # bit for bit: the simulator's results do not move
    else:
        assert got == math.hypot(x, y)
    true = math.hypot(x, y)
    assert math.isinf(true) or got == true or abs(got - true) <= 4e-16 * true


@given(doubles, doubles)
def test_row_norms_is_norm2_row_by_row(x, y):
    u = np.array([[x, y], [y, x], [0.0, 0.0]])
    got = row_norms(u)
    assert got[2] == 0.0
    for n, (a, b) in zip(got[:2], ((x, y), (y, x)), strict=True):
        if 2.2250738585072014e-308 <= a * a + b * b <= 1.7976931348623157e308:
            assert n == norm2(a, b)
        else:  # np.hypot and math.hypot may differ in the last bit
            true = math.hypot(a, b)
            assert n == true or abs(n - true) <= 4e-16 * true


@given(doubles, doubles)
def test_norm2_pow_keeps_the_generated_codes_own_squares(x, y):
    # The generated force code squared with ** (Python's ** and * round differently now and
    # then), and Python's ** raised OverflowError where * gives inf.
    try:
        s = x ** 2 + y ** 2
    except OverflowError:
        s = math.inf
    if 2.2250738585072014e-308 <= s <= 1.7976931348623157e308:
        assert norm2_pow(x, y) == math.sqrt(s)
    else:
        assert norm2_pow(x, y) == math.hypot(x, y) == norm_from_squares(s, x, y)


@given(exponents, st.floats(-math.pi, math.pi))
def test_clipping_a_huge_or_tiny_velocity_keeps_its_direction(e, angle):
    u = np.array([[math.cos(angle), math.sin(angle)]]) * 10.0 ** e
    for clip in (clip_norm, clip_columns):
        out = clip(u, 0.1)
        if e >= 0:  # over the limit: scaled to norm 0.1 (was 0 past 1e154)
            assert abs(math.hypot(*out[0]) - 0.1) <= 1e-15
            assert float(out[0] @ u[0]) > 0
        else:
            assert np.array_equal(out, u)


ONE = dataclasses.replace(load_scenario("paper"), trees=())


@given(exponents.filter(lambda e: e >= 3), st.floats(0.2, 0.9), st.floats(-0.9, -0.2))
def test_a_saturated_force_runs_at_max_speed_whatever_the_gain(e, x, y):
    # k_att from 1e3 to 1e300: the force is always far over max_speed, so one step moves the
    # robot exactly max_speed (was 0 once k_att * distance passed about 1.3e154).
    s = dataclasses.replace(
        ONE, potential=dataclasses.replace(ONE.potential, k_att=10.0 ** e, robots_repel=False),
        robots=dataclasses.replace(ONE.robots, count=1, battery=(90.0,), positions=((x, y),)))
    r = simulate(s, steps=1)
    step = r.positions[1, 0] - r.positions[0, 0]
    assert abs(math.hypot(*step) - s.robots.max_speed * s.sim.dt) <= 1e-12
    goal = r.targets[1, 0]
    toward = (goal - r.positions[0, 0]) / math.hypot(*(goal - r.positions[0, 0]))
    assert float(step @ toward) > 0.99 * s.robots.max_speed


@given(st.integers(160, 300))
def test_a_conic_pull_at_a_huge_distance_is_k_att(e):
    # The conic attraction's gradient is k_att times a unit vector; printed as an expanded
    # sqrt(gx^2 - 2 gx x + ...) it overflowed to a zero pull.
    gen = force_module(family_scenario("conic"))
    gx, gy = gen.grad_att(10.0 ** e, 0.0, 0.0, 0.0, 2.0)
    assert abs(gx - 2.0) <= 1e-15 and gy == 0.0
    hx, hy = gen.grad_att(3.0 * 10.0 ** -e, 4.0 * 10.0 ** -e, 0.0, 0.0, 1.0)
    assert abs(hx - 0.6) <= 1e-15 and abs(hy - 0.8) <= 1e-15
