"""The simulator's force is the scenario's own potential, for every family.

A split between the force the simulator integrates and the gradient the equilibria certify
would let the two analyse different potentials; these tests catch one.
"""

import dataclasses
import importlib.resources

import numpy as np
import pytest
from suite_helpers import assert_force_is_minus_gradient

from apfcheck.potential import PotentialModel
from apfcheck.potential._examples import FAMILY_KEYS_TOML, family_scenario
from apfcheck.potential.families import Family
from apfcheck.scenario import load_scenario
from apfcheck.sim import kernels, simulate
from apfcheck.sim.codegen import force_module, generate_force_source, kernels_for

FAMILIES = sorted(FAMILY_KEYS_TOML)


def test_checked_in_force_is_the_presets_generated_force():
    text = importlib.resources.files("apfcheck.sim").joinpath("_force_generated.py").read_text()
    for name in ("paper", "paper-code"):
        s = load_scenario(name)
        assert generate_force_source(Family.from_scenario(s)) == text
        assert kernels_for([s]) is kernels


def test_other_families_get_their_own_force():
    sources = {generate_force_source(Family.from_scenario(family_scenario(f)))
               for f in FAMILIES}
    assert len(sources) == len(FAMILIES)
    assert kernels_for([family_scenario("ge-cui")]) is not kernels
    assert kernels_for([family_scenario("ge-cui")]) is kernels_for([family_scenario("ge-cui")])


def _one_step_velocity(s):
    starts = ((0.2, 0.1), (0.3, -0.25), (-0.3, -0.05), (0.12, -0.12), (-0.8, -0.8))
    s = dataclasses.replace(
        s, potential=dataclasses.replace(s.potential, robots_repel=False),
        robots=dataclasses.replace(s.robots, max_speed=1e6, positions=starts),
        sim=dataclasses.replace(s.sim, dt=1e-3))
    r = simulate(s, steps=1)
    return s, r.positions[0], r.targets[1], (r.positions[1] - r.positions[0]) / s.sim.dt


@pytest.mark.parametrize("family", FAMILIES)
def test_kernel_step_is_minus_the_models_gradient(family):
    s, q, goals, u = _one_step_velocity(family_scenario(family))
    ref = -PotentialModel.from_scenario(s).numpy.gradient(q, goals)
    moving = np.linalg.norm(goals - q, axis=1) > 0
    assert moving.sum() >= 4
    np.testing.assert_allclose(u[moving], ref[moving], rtol=1e-7, atol=1e-9)


@pytest.mark.parametrize("family", FAMILIES)
def test_python_force_is_minus_the_models_gradient(family):
    s = family_scenario(family)
    s = dataclasses.replace(s, potential=dataclasses.replace(s.potential, robots_repel=False))
    rng = np.random.default_rng(11)
    pts = np.vstack([rng.uniform(-0.95, 0.95, (200, 2))]
                    + [np.asarray(t.center) + rng.uniform(-0.15, 0.15, (50, 2))
                       for t in s.trees])
    goal = np.array([0.3, -0.2])
    assert_force_is_minus_gradient(s, pts, goal, finite_at_least=250)
    assert force_module(s).FINITE_REACH in (True, False)
