"""Hypothesis suite of the simulator's own invariants (profiles from tests/conftest.py)."""

import dataclasses
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from apfcheck.falsify import scenarios
from apfcheck.scenario import load_scenario
from apfcheck.sim import Mode, simulate, simulate_batch
from apfcheck.sim.dynamics import control_points, si_to_unicycle, unicycle_point_velocity
from apfcheck.sim.kernels import _outside, _rep_reach

PAPER = load_scenario("paper")
CODE = load_scenario("paper-code")
SHORT = dataclasses.replace(PAPER, sim=dataclasses.replace(PAPER.sim, steps=150))
# The unicycle preset without its QP filter, so many examples stay fast.
CODE_FAST = dataclasses.replace(CODE, sim=dataclasses.replace(CODE.sim, steps=150, filter="none",
                                                              startup_steps=20))

drawn = scenarios(SHORT, vary=("starts", "battery", "gains", "dt"))


@given(drawn)
def test_battery_accounting(s):
    r = simulate(s)
    e = s.energy
    b = r.battery
    drop = b[:-1] - b[1:]
    recharged = r.mode[1:] == Mode.CHARGE
    clipped = b[1:] == 0.0
    flat = np.isclose(drop, e.decay_per_step, rtol=0, atol=1e-9)
    assert np.all(flat | recharged | (clipped & (drop <= e.decay_per_step + 1e-12)))
    assert np.all(b[1:][recharged] == e.recharge_to)
    assert np.all(b >= 0)


@given(drawn)
def test_fire_intensity_never_increases(s):
    r = simulate(s)
    assert np.all(np.diff(r.fire_intensity, axis=0) <= 0)
    out = r.fires_out_step
    for k, step in enumerate(out):
        if step is not None:
            assert r.fire_intensity[step, k] <= s.fire.threshold < r.fire_intensity[step - 1, k]


@settings(max_examples=10)
@given(drawn)
def test_determinism(s):
    a, b = simulate(s), simulate(s)
    for name in ("positions", "headings", "battery", "fire_intensity", "mode", "targets",
                 "min_barrier"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert a.events == b.events


@settings(max_examples=10)
@given(st.lists(drawn, min_size=2, max_size=4))
def test_batch_equals_individual_runs(batch):
    together = simulate_batch(batch, record=True)
    for s, r in zip(batch, together, strict=True):
        alone = simulate(s)
        assert np.array_equal(alone.positions, r.positions)
        assert np.array_equal(alone.battery, r.battery)
        assert alone.events == r.events
        assert alone.summary() == r.summary()


@given(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-np.pi, np.pi))
def test_projection_mapping_inverts(ux, uy, th):
    u = np.array([[ux, uy]])
    v, w = si_to_unicycle(u, [th], projection_distance=0.05)
    np.testing.assert_allclose(unicycle_point_velocity(v, w, [th], projection_distance=0.05), u,
                               atol=1e-12)


@settings(max_examples=10)
@given(scenarios(CODE_FAST, vary=("starts",)))
def test_unicycle_kernel_is_consistent(s):
    r = simulate(s)
    rob = s.robots
    np.testing.assert_allclose(
        r.control_points, control_points(r.positions, r.headings,
                                         projection_distance=rob.projection_distance),
        atol=1e-12)
    step = np.diff(r.positions, axis=0)
    heading = np.stack([np.cos(r.headings[:-1]), np.sin(r.headings[:-1])], axis=-1)
    # The axle only moves along its heading (no side slip) ...
    cross = step[..., 0] * heading[..., 1] - step[..., 1] * heading[..., 0]
    assert np.abs(cross).max() < 1e-12
    dt = s.sim.dt
    v = np.sum(step * heading, axis=-1) / dt
    dth = np.angle(np.exp(1j * np.diff(r.headings, axis=0)))
    w = dth / dt
    # ... and the implied wheel speeds respect the cap, |w| the angular limit.
    assert np.abs(w).max() <= rob.max_angular_speed + 1e-9
    wheels = np.abs(np.stack([2 * v - rob.base_length * w, 2 * v + rob.base_length * w])
                    / (2 * rob.wheel_radius))
    assert wheels.max() <= rob.max_wheel_speed + 1e-6


_length = st.floats(0, 10, allow_nan=False)


@given(_length, _length, st.integers(-64, 64), st.floats(0, 1e-8))
def test_distance_prefilter_never_changes_a_decision(rho0, off, ulps, rel):
    # The kernels skip a square root, and a repeller term, when
    # _outside(d2, _rep_reach(rho0, off)) holds.  d2 is drawn within a few ulps (or a tiny
    # relative step) of the threshold, where rounding bites: the skipped exact test must have
    # said "outside" too.
    reach = _rep_reach(rho0, off)
    d2 = reach * reach
    for _ in range(abs(ulps)):
        d2 = float(np.nextafter(d2, np.inf if ulps > 0 else 0.0))
    for x in (d2, d2 * (1 + rel), d2 * (1 - rel)):
        if _outside(x, reach):
            assert math.sqrt(x) > reach
            rho = -off + math.sqrt(x)
            assert rho > rho0 and rho != 0.0 and rho != -off
