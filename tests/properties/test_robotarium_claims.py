"""The simulation claims' witnesses are re-checked a second time on the Robotarium simulator
(package rps) where it is installed.  In CI (``CI=true``) a missing rps fails."""

from __future__ import annotations

import dataclasses
import functools
import importlib.util
from pathlib import Path

import pytest
from suite_helpers import require_rps

from apfcheck.scenario import dumps_scenario, load_scenario
from apfcheck.settings import get_profile

#: The re-checks carry the profile's replay window (Settings.replay_window).
WINDOW = get_profile("quick").replay_window

require_rps()

PROOF = Path(__file__).resolve().parents[2] / "proofs" / "claim_s3_simulation.py"


@pytest.fixture(scope="module")
def proof():
    spec = importlib.util.spec_from_file_location("claim_s3_simulation_for_test", PROOF)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _short_code(steps: int):
    s = load_scenario("paper-code")
    return dataclasses.replace(s, sim=dataclasses.replace(s.sim, steps=steps))


def test_burning_witness_is_confirmed_on_rps_too(proof):
    # 30 main-loop steps cannot put a fire out: a true sim.fires-extinguished witness.
    w = proof._witness(dumps_scenario(_short_code(30)), 180, (), functools.partial(
        proof._recheck_burning, window=WINDOW))
    res = w.recheck(w)
    assert res.ok, res.detail
    assert "Robotarium simulator (rps)" in res.method
    assert "on rps:" in res.detail


def test_a_false_witness_is_rejected_by_both(proof):
    # Claim that robots 1 and 2 overlap at step 10 of the script's start: they do not.
    w = proof._witness(dumps_scenario(_short_code(5)), 10, (0, 1), proof._replay_check(
        proof._measure_overlap, WINDOW))
    res = w.recheck(w)
    assert not res.ok
    assert "on rps:" in res.detail


def test_point_robot_witnesses_keep_one_recheck(proof):
    s = load_scenario("paper")
    s = dataclasses.replace(s, sim=dataclasses.replace(s.sim, steps=3))
    w = proof._witness(dumps_scenario(s), 2, (0, 1), proof._replay_check(
        proof._measure_overlap, WINDOW))
    res = w.recheck(w)
    assert "rps" not in res.method


def test_the_second_recheck_replays_on_rps_itself(proof):
    # The reference stepper ignores sim.engine; the second re-check must not silently repeat it.
    import numpy as np

    from apfcheck.sim import simulate, with_overrides

    on_rps = with_overrides(_short_code(10), engine="robotarium")
    tr = proof._trace(on_rps, steps=on_rps.sim.startup_steps + 10)
    run = simulate(on_rps, record=True)
    assert run.engine == "robotarium"
    np.testing.assert_array_equal(tr.positions, run.positions)
    np.testing.assert_array_equal(tr.intensity, run.fire_intensity)


def test_combined_recheck_keeps_the_independence_flag(proof):
    w = proof._witness(dumps_scenario(_short_code(30)), 180, (), functools.partial(
        proof._recheck_burning, window=WINDOW))
    res = w.recheck(w)
    assert res.ok and res.shares_code_with_finder is False
