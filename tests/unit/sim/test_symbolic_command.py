"""The simulator's command as SymPy expressions, and the identity command_i = -dJ/dq_i that
Theorem 2's proof rests on: it holds for J with each pair once and fails, naming the pair, for
a J (or a command) that counts a pair twice or not at all."""

import dataclasses

import numpy as np
import pytest
import sympy as sp

from apfcheck.errors import InvalidArgument
from apfcheck.potential import JointPotentialModel
from apfcheck.sim import apf_force
from apfcheck.sim.symbolic_command import (
    SimulatorCommand,
    command_is_minus_gradient,
    reduces_to_zero,
    simulator_command,
)


@pytest.fixture(scope="module")
def three(paper):
    return simulator_command(paper, n_robots=3), JointPotentialModel.from_scenario(paper,
                                                                                   n_robots=3)


def test_the_command_is_minus_the_gradient_of_j_with_each_pair_once(three):
    cmd, joint = three
    ident = command_is_minus_gradient(cmd, joint.expr)
    assert ident.holds and ident.failures == () and ident.describe_failures() == ""
    # One group per robot for the attraction, each tree and each other robot.
    assert len(ident.branches) == 3 * (1 + 2 + 2)
    assert {b.sources for b in ident.branches if b.robot == 1} == {
        ("attraction",), ("tree 1",), ("tree 2",), ("robot 1",), ("robot 3",)}


def test_a_j_that_counts_every_pair_twice_fails_on_exactly_the_pair_groups(three):
    cmd, joint = three
    ident = command_is_minus_gradient(cmd, joint.expr + sp.Add(*joint.pair_terms))
    assert not ident.holds
    # Robot i feels each of the two others: 3 robots x 2 pair groups, each off by a factor 2.
    assert len(ident.failures) == 6
    assert all(b.sources[0].startswith("robot ") and b.ratio == "2" for b in ident.failures)
    assert "2 times the command" in ident.describe_failures()


def test_a_j_without_one_pair_fails_on_that_pair_only(three):
    cmd, joint = three
    ident = command_is_minus_gradient(cmd, joint.expr - joint.pair_terms[0])  # pair (1, 2)
    assert {(b.robot, b.sources, b.ratio) for b in ident.failures} == {
        (0, ("robot 2",), "0"), (1, ("robot 1",), "0")}


def test_a_command_that_counts_a_pair_twice_fails_against_the_true_j(three):
    cmd, joint = three
    extra = next(t for t in cmd.terms[0] if t.source == "robot 2")
    doubled = SimulatorCommand(cmd.positions, cmd.goals,
                               (cmd.terms[0] + (extra,), *cmd.terms[1:]))
    ident = command_is_minus_gradient(doubled, joint.expr)
    (bad,) = ident.failures
    assert (bad.robot, bad.sources, bad.ratio) == (0, ("robot 2", "robot 2"), "1/2")


def test_a_command_without_pair_terms_fails_against_a_j_with_them(paper):
    alone = dataclasses.replace(paper, potential=dataclasses.replace(paper.potential,
                                                                     robots_repel=False))
    cmd = simulator_command(alone, n_robots=2)
    assert [t.source for t in cmd.terms[0]] == ["attraction", "tree 1", "tree 2"]
    ident = command_is_minus_gradient(cmd, JointPotentialModel.from_scenario(
        paper, n_robots=2).expr)
    assert {(b.robot, b.sources) for b in ident.failures} == {(0, ()), (1, ())}
    assert "no command term" in ident.describe_failures()


def test_the_identity_holds_in_surface_mode_with_its_body_offsets(paper):
    surface = dataclasses.replace(paper, potential=dataclasses.replace(paper.potential,
                                                                       distance="surface"))
    ident = command_is_minus_gradient(simulator_command(surface, n_robots=2),
                                      JointPotentialModel.from_scenario(surface,
                                                                        n_robots=2).expr)
    assert ident.holds


def test_the_symbolic_command_is_what_the_generated_force_code_computes(paper, three):
    # Ties the assembly (attraction, static repellers, every other robot once) to the force
    # the kernels run; apf_force shares the kernels' generated functions.
    cmd, _ = three
    rng = np.random.default_rng(11)
    fns = [sp.lambdify((*cmd.positions, *cmd.goals), cmd.command(i), "numpy")
           for i in range(3)]
    for _ in range(20):
        q = np.asarray(paper.trees[0].center) + rng.uniform(-0.2, 0.2, (3, 2))
        g = rng.uniform(-1, 1, (3, 2))
        got = np.array([f(*q.ravel(), *g.ravel()) for f in fns], dtype=float)
        np.testing.assert_allclose(got, apf_force(paper, q, g), rtol=1e-12, atol=1e-12)


def test_reduces_to_zero_binds_each_root_to_its_radicand():
    x, y, c = sp.symbols("x y c", real=True)
    r = sp.sqrt((x - c) ** 2 + y ** 2)
    flipped = ((c - x) ** 2 + y ** 2) ** sp.Rational(-1, 2)  # the same root, written c - x
    assert reduces_to_zero((x - c) / r - (x - c) * flipped) == 0
    assert reduces_to_zero(r - 1) != 0


def test_n_robots_is_validated(paper):
    with pytest.raises(InvalidArgument, match="n_robots=0"):
        simulator_command(paper, n_robots=0)
