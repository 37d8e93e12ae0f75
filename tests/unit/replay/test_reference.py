"""The reference stepper and the flow replay against the simulator, and their input checks."""

import numpy as np
import pytest

from apfcheck.errors import InvalidArgument
from apfcheck.replay import reference_run
from apfcheck.replay.flow import first_contact
from apfcheck.scenario import initial_positions, load_scenario
from apfcheck.sim import simulate


def test_reference_stepper_matches_the_kernels_before_chaos_sets_in():
    # Two correct implementations of the dt = 1 loop agree to rounding for hundreds of steps.
    s = load_scenario("paper")
    ref = reference_run(s, steps=400)
    sim = simulate(s, steps=400, record=True)
    assert np.abs(ref.positions - sim.positions).max() < 1e-9
    np.testing.assert_array_equal(ref.battery, sim.battery)


def test_reference_stepper_replays_the_unicycle_startup_with_the_filter():
    s = load_scenario("paper-code")
    ref = reference_run(s, steps=s.sim.startup_steps + 1)
    sim = simulate(s, steps=1, record=True)
    assert np.abs(ref.control_points - sim.control_points).max() < 1e-6


def test_idle_reading_changes_only_idle_robots():
    s = load_scenario("paper")
    stop = reference_run(s, steps=800, idle="stop")
    avoid = reference_run(s, steps=800, idle="avoid")
    # Until the first fire is out nobody is idle, so both readings give the same states.
    first_out = int(np.argmax(stop.intensity.min(axis=1) <= s.fire.threshold))
    np.testing.assert_array_equal(stop.positions[:first_out], avoid.positions[:first_out])


def test_reference_stepper_rejects_unknown_readings():
    with pytest.raises(InvalidArgument, match="idle"):
        reference_run(load_scenario("paper"), steps=1, idle="wander")


def test_flow_without_robot_repulsion_reaches_contact_and_with_it_does_not():
    code, paper = load_scenario("paper-code"), load_scenario("paper")
    starts = [[0.6, 0.0], [0.6, 0.05]]
    goals = [[0.7, -0.7], [0.7, -0.7]]
    assert first_contact(code, starts, goals, t_end=5.0, contact=0.04).robots == (0, 1)
    c = first_contact(paper, starts, goals, t_end=5.0, contact=0.04)
    assert c.robots is None and c.min_distance > 0.04


def test_flow_checks_shapes():
    s = load_scenario("paper")
    with pytest.raises(InvalidArgument, match="shape"):
        first_contact(s, initial_positions(s), [[0.0, 0.0]], t_end=1.0, contact=0.1)


def test_reference_stepper_restates_the_linear_cbf_filter():
    import dataclasses

    s = load_scenario("paper")
    s = dataclasses.replace(s, sim=dataclasses.replace(s.sim, filter="cbf"))
    ref = reference_run(s, steps=100)
    sim = simulate(s, steps=100, record=True)
    # Two QP solvers at their own tolerances: agreement to solver accuracy, not rounding.
    assert np.abs(ref.positions - sim.positions).max() < 1e-4


def _without_listed_start(s, **sim):
    import dataclasses

    return dataclasses.replace(
        s, robots=dataclasses.replace(s.robots, headings=None),
        sim=dataclasses.replace(s.sim, startup_targets=None, **sim))


def test_reference_stepper_starts_from_the_listed_headings_and_startup_targets():
    s = load_scenario("paper-code")
    ref = reference_run(s, steps=2)
    np.testing.assert_array_equal(ref.headings[0], np.array(s.robots.headings))
    np.testing.assert_array_equal(ref.targets[1], np.array(s.sim.startup_targets))
    assert set(ref.modes[1]) == {"startup"}


def test_reference_stepper_draws_unlisted_starts_as_the_scenario_format_documents():
    s = _without_listed_start(load_scenario("paper-code"), seed=7)
    ref = reference_run(s, steps=1)
    rng = np.random.default_rng([7, 1])
    heads = rng.uniform(-np.pi, np.pi, s.robots.count)
    targets = rng.uniform([-1.0, -1.0], [1.0, 1.0], (s.robots.count, 2))
    np.testing.assert_array_equal(ref.headings[0], heads)
    np.testing.assert_array_equal(ref.targets[1], targets)
    # The simulator reads the same documented rule (written separately there).
    sim = simulate(s, steps=1, record=True)
    np.testing.assert_array_equal(sim.initial_poses[:, 2], heads)
    np.testing.assert_array_equal(sim.startup_targets, targets)


def test_unfiltered_unicycle_startup_follows_the_position_controller_to_rounding():
    # No QP on either side: only the arithmetic of the controller, clip and wheel round trip.
    s = load_scenario("paper-code")
    import dataclasses

    s = dataclasses.replace(s, sim=dataclasses.replace(s.sim, filter="none"))
    ref = reference_run(s, steps=s.sim.startup_steps + 1)
    sim = simulate(s, steps=1, record=True)
    assert np.abs(ref.positions - sim.positions).max() < 1e-12
    assert np.abs(ref.headings - sim.headings).max() < 1e-12
    # The start-up phase has no potential field: robots head straight for their targets.
    first = ref.control_points[1] - ref.control_points[0]
    towards = np.array(s.sim.startup_targets) - ref.control_points[0]
    cos = (first * towards).sum(1) / np.linalg.norm(first, axis=1) / np.linalg.norm(towards,
                                                                                     axis=1)
    assert cos.min() > 0.5


def test_reference_linear_cbf_reads_the_scenarios_alpha_and_d_min():
    import dataclasses

    s = load_scenario("paper")
    s = dataclasses.replace(s, sim=dataclasses.replace(s.sim, filter="cbf"),
                            cbf=dataclasses.replace(s.cbf, alpha=2.0, d_min=0.17))
    ref = reference_run(s, steps=60)
    sim = simulate(s, steps=60, record=True)
    assert np.abs(ref.positions - sim.positions).max() < 1e-4
    # alpha * dt = 2 lets robots 3 and 5 through d_min at step 5 in both (the same violation).
    for tr in (ref, sim):
        d = tr.positions[5, 2] - tr.positions[5, 4]
        assert float(d @ d) - 0.17 ** 2 < -1e-3


def test_reference_linear_cbf_poses_the_per_robot_qp_of_section_2_6_as_the_filter_does():
    import dataclasses

    s = load_scenario("paper")
    s = dataclasses.replace(s, sim=dataclasses.replace(s.sim, filter="cbf"),
                            cbf=dataclasses.replace(s.cbf, variant="per-robot"))
    ref = reference_run(s, steps=100)
    sim = simulate(s, steps=100, record=True)
    assert np.abs(ref.positions - sim.positions).max() < 1e-4
    joint = simulate(dataclasses.replace(s, cbf=dataclasses.replace(s.cbf,
                                                                    variant="centralised")),
                     steps=100, record=True)
    assert np.abs(joint.positions - sim.positions).max() > 1e-3  # the variant is used


def _same_trace(a, b) -> None:
    for name in ("positions", "control_points", "headings", "battery", "intensity",
                 "targets", "modes"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype, name
        np.testing.assert_array_equal(x, y, err_msg=name)


@pytest.mark.parametrize("preset", ["paper", "paper-code"])
def test_a_prefix_of_a_longer_replay_is_the_shorter_replay(preset):
    # The claims cut one whole replay to each witness's length; that must be what a replay
    # stopped there gives, mode strings' width included.
    import dataclasses

    s = load_scenario(preset)
    s = dataclasses.replace(s, sim=dataclasses.replace(s.sim, steps=40))
    whole = reference_run(s)
    total = s.sim.startup_steps + s.sim.steps
    assert whole.steps_run == total
    for k in sorted({1, 2, s.sim.startup_steps, s.sim.startup_steps + 1, total - 1} - {0}):
        _same_trace(whole.prefix(k), reference_run(s, steps=k))
    assert whole.prefix(total + 5) is whole and whole.prefix(None) is whole
    with pytest.raises(InvalidArgument, match="steps >= 1"):
        whole.prefix(0)


def test_a_prefix_past_an_early_stop_is_the_stopped_replay():
    # With stop_when_fires_out the replay ends when the last fire is out; asking for more
    # steps than that gives the stopped replay, as the stepper itself does.
    import dataclasses

    s = load_scenario("paper")
    fires = tuple(dataclasses.replace(f, intensity=s.fire.threshold + 0.003) for f in s.fires)
    s = dataclasses.replace(s, fires=fires,
                            sim=dataclasses.replace(s.sim, stop_when_fires_out=True))
    whole = reference_run(s)
    assert whole.steps_run < s.sim.startup_steps + s.sim.steps
    _same_trace(whole.prefix(whole.steps_run + 10), reference_run(s, steps=whole.steps_run + 10))
    _same_trace(whole.prefix(whole.steps_run - 1), reference_run(s, steps=whole.steps_run - 1))
