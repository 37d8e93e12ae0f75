"""An episode cut at its goal switches, and the joint potential J at the start of each piece.

Between two goal switches every robot does one of three things: it follows ``-dJ/dq_i`` with
its attraction to a fixed goal (``"goal"``: seeking, extinguishing, returning, charging), it
follows the repulsive part only (``"repel"``: idle under ``sim.idle = "avoid"``), or it holds
still (``"still"``: idle under ``"stop"``, depleted).  :func:`goal_segments` reads those roles
from a recorded :class:`~apfcheck.sim.SimResult`; :func:`segment_energy` evaluates, exactly,
the J whose negative gradient the moving robots follow on one segment
(:mod:`apfcheck.sim.symbolic_command` proves that identity).

J keeps only the terms that move: the attraction of every ``"goal"`` robot, the static terms
of every moving robot and every pair with at least one moving member.  What it leaves out (a
held-still robot's own terms, a pair of two held-still robots) is constant on the segment, so
it changes neither the flow nor the argument, and leaving it out only tightens the bound.

This module reads a finished episode; it never steps the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from apfcheck.errors import InvalidArgument
from apfcheck.potential.symbolic import JointPotentialModel, exact
from apfcheck.scenario.model import Scenario
from apfcheck.sim.result import SimResult
from apfcheck.sim.state import Mode

__all__ = ["GoalSegment", "goal_segments", "segment_energy"]

_GOAL_MODES = (Mode.SEEK, Mode.EXTINGUISH, Mode.RETURN, Mode.CHARGE)


@dataclass(frozen=True)
class GoalSegment:
    """One piece of an episode with fixed goals.

    ``start`` is the trace index of the state the piece starts from, ``end`` that of the state
    where the next piece starts (the last state for the last piece).  ``roles[i]`` is
    ``"goal"``, ``"repel"`` or ``"still"``; ``goals[i]`` is robot i's goal for ``"goal"``,
    else None.
    """

    start: int
    end: int
    roles: tuple[str, ...]
    goals: tuple[tuple[float, float] | None, ...]

    @property
    def moving(self) -> tuple[int, ...]:
        """Robots that move on this piece."""
        return tuple(i for i, r in enumerate(self.roles) if r != "still")


def _role(mode: int, idle_avoids: bool) -> str:
    if mode in _GOAL_MODES:
        return "goal"
    if mode == Mode.IDLE and idle_avoids:
        return "repel"
    if mode in (Mode.IDLE, Mode.DEPLETED):
        return "still"
    raise InvalidArgument(f"mode code {mode} has no APF role (start-up phase?)")


def goal_segments(result: SimResult) -> tuple[GoalSegment, ...]:
    """Cut a recorded episode's main loop at every goal switch.

    Row t of ``mode`` and ``targets`` says what a robot did during the step from state t-1 to
    state t, so a switch seen at row t starts a piece at state t-1.  Seeking and extinguishing
    the same fire is one goal; a held-still robot's target (its own position) is not read.

    Raises
    ------
    InvalidArgument
        If the result holds no traces (run it with ``record=True``).

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> from apfcheck.sim import simulate
    >>> segs = goal_segments(simulate(load_scenario("paper"), steps=600, record=True))
    >>> [(g.start, g.end) for g in segs]
    [(0, 497), (497, 600)]
    >>> segs[1].goals[2]
    (0.0, -0.5)
    """
    if result.mode is None or result.targets is None:
        raise InvalidArgument("goal_segments needs a recorded episode, got a result without "
                              "traces (simulate(..., record=True))")
    idle_avoids = result.scenario.sim.idle == "avoid"
    first = result.startup_steps + 1
    out: list[GoalSegment] = []
    last = None
    for t in range(first, result.steps_run + 1):
        roles = tuple(_role(int(m), idle_avoids) for m in result.mode[t])
        goals = tuple((float(result.targets[t, i, 0]), float(result.targets[t, i, 1]))
                      if r == "goal" else None for i, r in enumerate(roles))
        if (roles, goals) != last:
            if out:
                out[-1] = GoalSegment(out[-1].start, t - 1, out[-1].roles, out[-1].goals)
            out.append(GoalSegment(t - 1, result.steps_run, roles, goals))
            last = (roles, goals)
    return tuple(out)


def segment_energy(scenario: Scenario, points, segment: GoalSegment) -> sp.Expr:
    """Exact J at the state ``points`` (N, 2) with ``segment``'s goals and roles.

    The coordinates enter as the decimals they print as (:func:`exact`); the result is an
    exact algebraic number (Piecewise switches decided exactly).

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> s = load_scenario("paper")
    >>> seg = GoalSegment(0, 1, ("goal", "still"), ((0.5, 0.5), None))
    >>> segment_energy(s, [[0.5, 0.0], [0.5, 0.1]], seg)  # 1/2 0.5^2 + 0.3/2 (1/0.1 - 1/0.2)^2
    31/8
    """
    pts = np.asarray(points, dtype=float)
    n = len(segment.roles)
    if pts.shape != (n, 2):
        raise InvalidArgument(f"points must have shape ({n}, 2), got points.shape={pts.shape}")
    joint = JointPotentialModel.from_scenario(scenario, n_robots=n)
    single = joint.single
    x, y, gx, gy = single.symbols
    q = [(exact(float(a)), exact(float(b))) for a, b in pts]
    terms = []
    for i, role in enumerate(segment.roles):
        if role == "still":
            continue
        here = {x: q[i][0], y: q[i][1]}
        if role == "goal":
            goal = segment.goals[i]
            terms.append(single.attractive.xreplace(
                {**here, gx: exact(goal[0]), gy: exact(goal[1])}))
        terms.append(single.repulsive.xreplace(here))
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)] if joint.robots_repel else []
    values = dict(zip(joint.positions, [c for p in q for c in p], strict=True))
    for (i, j), term in zip(pairs, joint.pair_terms, strict=True):
        if segment.roles[i] != "still" or segment.roles[j] != "still":
            terms.append(term.xreplace(values))
    return sp.Add(*terms)
