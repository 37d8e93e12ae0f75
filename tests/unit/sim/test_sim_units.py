"""Unit tests of the simulator's pieces: validation, allocation, monitors, results, filter hook."""

import builtins
import dataclasses
import json
import math

import numpy as np
import pytest

from apfcheck.errors import InvalidArgument, SolverFailure
from apfcheck.scenario import load_scenario
from apfcheck.sim import Mode, nearest_energy_assignment, simulate, simulate_batch, with_overrides
from apfcheck.sim.monitors import (
    MONITORS,
    battery_never_zero,
    fires_out_within,
    low_battery_reaches_dock,
    run_monitors,
)


def test_bad_arguments_are_named(paper):
    with pytest.raises(InvalidArgument, match="steps"):
        simulate(paper, steps=0)
    with pytest.raises(InvalidArgument, match="filter"):
        simulate(paper, filter="magic")
    with pytest.raises(InvalidArgument, match="seed"):
        simulate(paper, seed=-1)
    with pytest.raises(InvalidArgument, match="record"):
        simulate(paper, record="yes")
    with pytest.raises(InvalidArgument, match="scenario"):
        simulate("paper")


def test_batch_rejects_mixed_structure(paper):
    other = load_scenario("paper-code")
    with pytest.raises(InvalidArgument, match="share a batch"):
        simulate_batch([paper, other])


def test_trace_shapes_and_modes(paper):
    r = simulate(paper, steps=40)
    n, f = paper.robots.count, len(paper.fires)
    assert r.positions.shape == (41, n, 2) and r.headings.shape == (41, n)
    assert r.battery.shape == (41, n) and r.fire_intensity.shape == (41, f)
    assert r.mode.shape == (41, n) and r.targets.shape == (41, n, 2)
    assert r.min_barrier.shape == (41,)
    assert set(np.unique(r.mode)) <= {int(m) for m in Mode}
    with pytest.raises(ValueError):
        r.positions[0, 0, 0] = 1.0  # frozen


def test_summary_keys_and_json(paper):
    s = simulate(paper, steps=50, record=False).summary()
    for key in ("steps_run", "fires_out_step", "robots", "min_robot_distance",
                "min_tree_distance", "collisions", "boundary_violations", "stuck_robots"):
        assert key in s
    assert set(s["robots"][0]) >= {"min_battery", "low_battery_steps", "recharge_steps"}
    assert s["fires_out_step"] == [None, None, None]
    json.dumps(s, allow_nan=False)


def test_min_barrier_matches_positions(paper):
    r = simulate(paper, steps=30)
    d2 = np.sum((r.positions[:, :, None] - r.positions[:, None]) ** 2, axis=-1)
    iu = np.triu_indices(paper.robots.count, 1)
    ref = (d2[:, iu[0], iu[1]] - (2 * paper.robots.radius) ** 2).min(axis=1)
    np.testing.assert_allclose(r.min_barrier, ref, rtol=1e-12, atol=1e-15)


def test_nearest_energy_prefers_charged_robot():
    # Both robots equally far from the one fire; the fuller battery wins it first.
    out = nearest_energy_assignment([[0, 0], [2, 0]], [40, 90], [[1, 0]], [True],
                                    low_threshold=25, recharge_to=100)
    assert out.tolist() == [0, 0]
    out = nearest_energy_assignment([[0, 0], [2, 0], [5, 5]], [40, 90, 20],
                                    [[1, 0], [3, 0]], [True, True],
                                    low_threshold=25, recharge_to=100)
    assert out.tolist() == [0, 1, -1]
    with pytest.raises(InvalidArgument):
        nearest_energy_assignment([[0, 0]], [1, 2], [[0, 0]], [True], low_threshold=1,
                                  recharge_to=2)


def test_monitors_on_depleting_run(paper):
    low = dataclasses.replace(paper, robots=dataclasses.replace(
        paper.robots, battery=(95.0, 90.0, 95.0, 0.1, 85.0)))
    r = simulate(low, steps=100, record=False)
    m = battery_never_zero(r)
    assert not m.holds and m.robots == (3,) and m.margin == 0.0
    assert fires_out_within(r).margin < 0
    assert set(run_monitors(r)) == set(MONITORS)
    d = low_battery_reaches_dock(r, within=10)
    assert d.margin == 10 - 100 and d.robots == (3,) and d.step == 0
    with pytest.raises(InvalidArgument):
        low_battery_reaches_dock(r, within=0)


def test_filter_hook_never_runs_unfiltered(monkeypatch, paper):
    real_import = builtins.__import__

    def no_cbf(name, *args, **kwargs):
        if name.startswith("apfcheck.cbf"):
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_cbf)
    with pytest.raises(SolverFailure, match=r"apfcheck\.cbf not available"):
        simulate(paper, steps=3, filter="cbf")


def test_cbf_filter_keeps_bodies_apart(paper):
    r = simulate(paper, steps=60, filter="cbf", record=False)
    assert r.filter == "cbf"
    assert r.min_robot_distance.value > 2 * paper.robots.radius - 1e-6


def test_seed_override_changes_starts(paper):
    a = simulate(paper, steps=1)
    b = simulate(with_overrides(paper, seed=1), steps=1)
    assert not np.array_equal(a.positions[0], b.positions[0])
    assert math.isfinite(a.min_robot_distance.value)
