"""Theorem 2's computed argument: it fails, and says why, when the simulator's command is not
-dJ/dq_i; in the surface variant its bound keeps the bodies apart on every segment."""

import dataclasses
from pathlib import Path

import pytest

from apfcheck.claims import Status, collect_claims
from apfcheck.scenario import load_scenario
from apfcheck.sim import symbolic_command
from apfcheck.sim.symbolic_command import SimulatorCommand

PROOFS = Path(__file__).resolve().parents[3] / "proofs"


@pytest.fixture(scope="module")
def thm2_proof():
    (claim,) = [c for c in collect_claims([PROOFS], include_builtin=False)
                if c.spec.id == "thm2.collision-avoidance"]
    return claim.func.__globals__["_thm2_proof"]


def test_a_simulator_that_counts_a_pair_twice_makes_the_proof_fail(thm2_proof, monkeypatch):
    real = symbolic_command.simulator_command

    def doubled(scenario, **kwargs):
        cmd = real(scenario, **kwargs)
        pair = next(t for t in cmd.terms[0] if t.source == "robot 2")
        return SimulatorCommand(cmd.positions, cmd.goals,
                                (cmd.terms[0] + (pair,), *cmd.terms[1:]))

    monkeypatch.setattr(symbolic_command, "simulator_command", doubled)
    v = thm2_proof(load_scenario("paper"))
    assert v.status is Status.INCONCLUSIVE
    assert "the simulator's command is not -dJ/dq_i" in v.message
    assert "robot 1, robot 2, robot 2" in v.evidence["reason"]
    assert v.evidence["command_identity"]["holds"] is False


def test_with_the_pole_at_contact_every_segment_keeps_the_bodies_apart(thm2_proof):
    s = load_scenario("paper")
    surface = dataclasses.replace(s, potential=dataclasses.replace(s.potential,
                                                                   distance="surface"))
    v = thm2_proof(surface)
    assert v.status is Status.PROVED
    rows = v.evidence["segments"]
    moving = [r for r in rows if r["pair_distance_bound"] is not None]
    assert moving and all(r["pair_distance_bound"] > 2 * s.robots.radius for r in moving)
    assert "keeps robots out of tree bodies" in v.evidence["tree_entry"]
    assert "Tree bodies can be entered" not in v.message
