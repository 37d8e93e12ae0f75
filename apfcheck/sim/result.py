"""Frozen simulation results: the traces, the events and the JSON summary other tools read.

This module only holds data and derives summaries from it; plotting lives in
:mod:`apfcheck.sim.plot` and the stepping in :mod:`apfcheck.sim.loop`.

Step numbers everywhere are trace indices: row ``t`` of a trace is the state after ``t`` steps,
counting the start-up phase, so the main loop's step is ``t - startup_steps``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from apfcheck.scenario import Scenario
from apfcheck.sim.state import EventKind, Mode

__all__ = ["Event", "Extremum", "SimResult"]


@dataclass(frozen=True)
class Event:
    """Something that happened at one step.

    Parameters
    ----------
    step
        Trace index at which the condition first held.
    kind
        Name of an :class:`~apfcheck.sim.state.EventKind`, lower case (``"collision"``...).
    robots
        Robots involved (for ``fire_out`` the fire index is in ``detail``).
    detail
        JSON-able facts, e.g. the distance at onset.

    Examples
    --------
    >>> Event(12, "collision", (0, 3), {"distance": 0.13}).robots
    (0, 3)
    """

    step: int
    kind: str
    robots: tuple[int, ...]
    detail: Mapping[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The summary form ``{"step", "kind", "robots", **detail}``."""
        return {"step": self.step, "kind": self.kind, "robots": list(self.robots),
                **dict(self.detail)}


@dataclass(frozen=True)
class Extremum:
    """The worst value of a checked quantity over a run, and where it happened.

    ``value`` is ``inf`` when the quantity never existed (one robot has no pair), and ``step``
    is then ``-1``.
    """

    value: float
    step: int
    robots: tuple[int, ...]
    other: int = -1
    """Second index where it applies: the tree for tree distances, else -1."""


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclass(frozen=True, eq=False)
class SimResult:
    """One simulated episode.

    Traces are ``None`` unless the run recorded them (``record=True``); ``min_barrier`` is
    always kept.  Shapes, with ``T = steps_run``: ``positions`` (T+1, N, 2) robot centres,
    ``headings`` (T+1, N), ``control_points`` (T+1, N, 2), ``battery`` (T+1, N),
    ``fire_intensity`` (T+1, F), ``mode`` (T+1, N) :class:`~apfcheck.sim.state.Mode` codes
    (row t: what the robot did during the step that led to t; row 0 repeats row 1),
    ``targets`` (T+1, N, 2) the goal it pursued, ``min_barrier`` (T+1,) the minimum over pairs of
    ``||p_i - p_j||^2 - (2 r)^2`` (r the robot radius; ``inf`` for one robot).

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> from apfcheck.sim import simulate
    >>> r = simulate(load_scenario("paper"), steps=20)
    >>> r.positions.shape, r.summary()["steps_run"]
    ((21, 5, 2), 20)
    """

    scenario: Scenario
    steps_run: int
    dt: float
    startup_steps: int
    filter: str
    event_table: tuple[np.ndarray, np.ndarray, tuple[Event, ...]] = field(repr=False)
    """Raw kernel events ``(rows (E, 4) [step, kind, a, c], values (E,), extra events)``;
    decoded lazily into :attr:`events` (a batch can log millions)."""
    min_barrier: np.ndarray
    min_robot_distance: Extremum
    min_tree_distance: Extremum
    min_tree_gap: Extremum
    min_arena_margin: Extremum
    min_collision_gap: Extremum
    min_battery: tuple[Extremum, ...]
    fires_out_step: tuple[int | None, ...]
    final_battery: np.ndarray
    final_intensity: np.ndarray
    events_dropped: int = 0
    positions: np.ndarray | None = None
    headings: np.ndarray | None = None
    control_points: np.ndarray | None = None
    battery: np.ndarray | None = None
    fire_intensity: np.ndarray | None = None
    mode: np.ndarray | None = None
    targets: np.ndarray | None = None
    initial_poses: np.ndarray | None = None
    """(N, 3) rows ``[x, y, theta]`` before the start-up phase (theta 0 for point robots)."""
    startup_targets: np.ndarray | None = None
    """(N, 2) goals of the start-up phase (meaningless when ``startup_steps`` is 0)."""
    engine: str = "apfcheck"
    """Who integrated the motion: ``"apfcheck"`` (compiled kernels), ``"robotarium"``, or
    ``"trace"`` (nobody: recorded poses scored by :mod:`apfcheck.sim.recorded`)."""

    def __post_init__(self) -> None:
        for name in ("min_barrier", "final_battery", "final_intensity", "positions", "headings",
                     "control_points", "battery", "fire_intensity", "mode", "targets",
                     "initial_poses", "startup_targets"):
            arr = getattr(self, name)
            if arr is not None:
                arr.setflags(write=False)

    @cached_property
    def events(self) -> tuple[Event, ...]:
        """Every :class:`Event` of the run, in step order."""
        rows, values, extra = self.event_table
        decoded = [decode_event(r, v) for r, v in zip(rows.tolist(), values.tolist(),
                                                          strict=True)]
        return tuple(sorted(decoded + list(extra), key=lambda e: e.step))

    @property
    def recorded(self) -> bool:
        """Whether full traces were kept."""
        return self.positions is not None

    def events_of(self, kind: str) -> tuple[Event, ...]:
        """Events of one kind, in step order."""
        return tuple(e for e in self.events if e.kind == kind)

    def plot(self, path=None, **kwargs):
        """Draw the trajectories (see :func:`apfcheck.sim.plot.plot_trajectories`)."""
        from apfcheck.sim.plot import plot_trajectories

        return plot_trajectories(self, path, **kwargs)

    def summary(self) -> dict[str, Any]:
        """The JSON summary ``apfcheck simulate`` writes (keys fixed by issue 4).

        ``steps_run``, ``fires_out_step`` (null while burning), ``robots`` (per robot
        ``min_battery``, ``low_battery_steps``, ``recharge_steps``), ``min_robot_distance``
        (centre to centre), ``min_tree_distance`` (centre to tree centre), ``collisions``
        (Robotarium-style), ``boundary_violations``, ``stuck_robots`` and ``non_finite_forces``
        (robots held still on a pole of the field) as event lists, plus extra keys.  Infinite
        values (no pair, no tree) are null.
        """
        low = self.events_of("low_battery")
        rech = self.events_of("recharge")
        robots = []
        for i, mb in enumerate(self.min_battery):
            robots.append({
                "min_battery": float(mb.value),
                "min_battery_step": mb.step,
                "low_battery_steps": [e.step for e in low if e.robots == (i,)],
                "recharge_steps": [e.step for e in rech if e.robots == (i,)],
                "final_battery": float(self.final_battery[i]),
            })

        def ext(x: Extremum, names: tuple[str, ...]) -> dict[str, Any]:
            return {"value": _finite(x.value), "step": x.step, "robots": list(x.robots),
                    **({names[0]: x.other} if names else {})}

        return {
            "scenario": self.scenario.name,
            "steps_run": self.steps_run,
            "startup_steps": self.startup_steps,
            "main_loop_steps": max(self.steps_run - self.startup_steps, 0),
            "dt": self.dt,
            "filter": self.filter,
            "engine": self.engine,
            "initial_poses": None if self.initial_poses is None else self.initial_poses.tolist(),
            "startup_targets": (None if self.startup_targets is None
                                else self.startup_targets.tolist()),
            "fires_out_step": list(self.fires_out_step),
            "fires_out_order": [k for k, _ in sorted(
                ((k, s) for k, s in enumerate(self.fires_out_step) if s is not None),
                key=lambda ks: (ks[1], ks[0]))],
            "final_fire_intensity": [float(x) for x in self.final_intensity],
            "robots": robots,
            "min_robot_distance": _finite(self.min_robot_distance.value),
            "min_robot_distance_at": ext(self.min_robot_distance, ()),
            "min_tree_distance": _finite(self.min_tree_distance.value),
            "min_tree_distance_at": ext(self.min_tree_distance, ("tree",)),
            "min_tree_surface_gap": _finite(self.min_tree_gap.value),
            "min_collision_gap": _finite(self.min_collision_gap.value),
            "min_barrier": _finite(float(np.min(self.min_barrier))),
            "collisions": [e.to_json() for e in self.events_of("collision")],
            "body_overlaps": [e.to_json() for e in self.events_of("body_overlap")],
            "tree_collisions": [e.to_json() for e in self.events_of("tree")],
            "boundary_violations": [e.to_json() for e in self.events_of("boundary")],
            "wheel_limit_events": [e.to_json() for e in self.events_of("wheel")],
            "stuck_robots": [e.to_json() for e in self.events_of("stuck")],
            "filter_events": [e.to_json() for e in self.events_of("filter")],
            "depleted": [e.to_json() for e in self.events_of("depleted")],
            "non_finite_forces": [e.to_json() for e in self.events_of("non_finite_force")],
            "events_dropped": self.events_dropped,
            "mode_codes": {m.name.lower(): int(m) for m in Mode},
        }


EVENT_NAMES = {int(k): k.name.lower() for k in EventKind}
_PAIR_KINDS = {int(EventKind.COLLISION), int(EventKind.BODY_OVERLAP)}
_BATTERY_KINDS = {int(EventKind.LOW_BATTERY), int(EventKind.RECHARGE), int(EventKind.DEPLETED)}


def decode_event(row, value: float) -> Event:
    """Turn one kernel event row ``[step, kind, a, c]`` and its value into an :class:`Event`."""
    step, kind, a, c = (int(x) for x in row[:4])
    name = EVENT_NAMES[kind]
    if kind in _PAIR_KINDS:
        return Event(step, name, (a, c), {"distance": float(value)})
    if kind == int(EventKind.TREE):
        return Event(step, name, (a,), {"tree": c, "gap": float(value)})
    if kind == int(EventKind.FIRE_OUT):
        return Event(step, name, (), {"fire": a, "robots_in_range": c,
                                      "intensity": float(value)})
    if kind == int(EventKind.WHEEL):
        return Event(step, name, (a,), {"wheel_speed": float(value)})
    if kind == int(EventKind.STUCK):
        return Event(step, name, (a,), {"progress": float(value)})
    if kind in _BATTERY_KINDS:
        return Event(step, name, (a,), {"battery": float(value)})
    return Event(step, name, (a,), {})
