"""A robot on a pole of the field is held still and logged.

Validation rejects a start on a pole, so the pole is reached by placing a robot on a tree
centre in the batch state, as a mid-run state would.
"""

import dataclasses

import numpy as np

from apfcheck.scenario import load_scenario
from apfcheck.sim import loop, simulate
from apfcheck.sim.monitors import no_stuck_robot


def _run_with_robot_on_tree(monkeypatch, robot=2, steps=40):
    s = load_scenario("paper")
    s = dataclasses.replace(s, sim=dataclasses.replace(s.sim, steps=steps))
    tree = s.trees[0].center
    real = loop.build_batch

    def on_pole(scenarios):
        st = real(scenarios)
        st.positions[:, robot] = tree  # centre distance: the pole is the tree centre
        return st

    monkeypatch.setattr(loop, "build_batch", on_pole)
    return s, simulate(s, record=True)


def test_robot_on_a_tree_centre_raises_one_non_finite_force_event(monkeypatch):
    s, r = _run_with_robot_on_tree(monkeypatch)
    assert s.potential.distance == "center"
    ev = r.events_of("non_finite_force")
    assert [(e.step, e.robots) for e in ev] == [(0, (2,))]  # first occurrence only
    # Held still for the whole run, while the others moved.
    assert np.all(r.positions[:, 2] == r.positions[0, 2])
    assert not np.all(r.positions[:, 0] == r.positions[0, 0])
    summary = r.summary()
    assert summary["non_finite_forces"] == [{"step": 0, "kind": "non_finite_force",
                                             "robots": [2]}]


def test_the_stuck_monitor_sees_the_pole_before_a_window_passes(monkeypatch):
    _, r = _run_with_robot_on_tree(monkeypatch, steps=40)
    assert r.events_of("stuck") == ()  # 40 steps: no stuck window closed
    m = no_stuck_robot(r)
    assert not m.holds
    assert (m.step, m.robots) == (0, (2,))
    assert m.detail["non_finite_force_events"] == 1


def test_a_normal_run_logs_no_non_finite_force():
    r = simulate(load_scenario("paper"), steps=200, record=False)
    assert r.events_of("non_finite_force") == ()
    assert r.summary()["non_finite_forces"] == []


def test_simulate_prints_the_count(monkeypatch, tmp_path):
    from typer.testing import CliRunner

    from apfcheck.cli import app

    s = load_scenario("paper")
    real = loop.build_batch

    def on_pole(scenarios):
        st = real(scenarios)
        st.positions[:, 1] = s.trees[0].center
        return st

    monkeypatch.setattr(loop, "build_batch", on_pole)
    out = CliRunner().invoke(app, ["simulate", "--scenario", "paper", "--steps", "20"])
    assert out.exit_code == 0, out.output
    assert "non-finite force 1" in out.output

