"""The simulator's generated force code is the SymPy model's gradient, to 1e-9."""

import dataclasses
import importlib.resources

import numpy as np
import pytest
from suite_helpers import assert_force_is_minus_gradient

from apfcheck.potential import JointPotentialModel
from apfcheck.scenario import load_scenario
from apfcheck.sim import apf_force, simulate
from apfcheck.sim.codegen import generate_force_source


def test_checked_in_code_matches_generator():
    text = importlib.resources.files("apfcheck.sim").joinpath("_force_generated.py").read_text()
    assert text == generate_force_source()


@pytest.mark.parametrize("name", ["paper", "paper-code"])
def test_static_force_matches_numpy_gradient(name):
    s = load_scenario(name)
    one = dataclasses.replace(s, potential=dataclasses.replace(s.potential, robots_repel=False))
    rng = np.random.default_rng(3)
    pts = rng.uniform(-0.95, 0.95, (400, 2))
    # Include points inside every repeller's influence radius, where the force is large.
    pts = np.vstack([pts] + [np.asarray(t.center) + rng.uniform(-0.15, 0.15, (40, 2))
                             for t in (*s.trees, *s.fires)])
    goal = np.array([0.3, -0.2])
    assert_force_is_minus_gradient(one, pts, goal, finite_at_least=500)


def test_pair_force_matches_joint_model():
    s = load_scenario("paper")
    joint = JointPotentialModel.from_scenario(s, n_robots=3).numpy
    rng = np.random.default_rng(5)
    for _ in range(30):
        q = rng.uniform(-0.3, 0.3, (3, 2))
        g = rng.uniform(-1, 1, (3, 2))
        np.testing.assert_allclose(apf_force(s, q, g), -joint.gradient(q, g), rtol=1e-9,
                                   atol=1e-9)


def test_kernel_step_is_the_unsaturated_force():
    s = load_scenario("paper")
    s = dataclasses.replace(
        s, robots=dataclasses.replace(s.robots, max_speed=1e6,
                                      positions=((0.2, 0.1), (0.3, 0.12), (-0.3, -0.05),
                                                 (0.8, 0.8), (-0.8, -0.8))),
        sim=dataclasses.replace(s.sim, dt=1e-3))
    r = simulate(s, steps=1)
    u = (r.positions[1] - r.positions[0]) / s.sim.dt
    ref = -JointPotentialModel.from_scenario(s).numpy.gradient(r.positions[0], r.targets[1])
    np.testing.assert_allclose(u, ref, rtol=1e-9, atol=1e-9)
