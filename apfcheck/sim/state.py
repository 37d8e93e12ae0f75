"""Simulator state: the mode and event codes, the packed parameters and the batch arrays.

This module owns the array layout the kernels read and write, and how a validated
:class:`~apfcheck.scenario.Scenario` becomes those arrays.  It must not step the dynamics
(:mod:`apfcheck.sim.kernels`) or interpret results (:mod:`apfcheck.sim.result`).

Shapes: ``B`` scenarios in the batch, ``N`` robots, ``F`` fires, ``M`` trees, ``R`` static
repellers (trees, and fires once per ``fire_rho0`` when fires repel).
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from apfcheck.errors import InvalidArgument
from apfcheck.potential import static_repellers
from apfcheck.scenario import Scenario, initial_positions

__all__ = [
    "ROBOTARIUM_GAMMA",
    "ROBOTARIUM_SAFETY_RADIUS",
    "STARTUP_GAIN",
    "STARTUP_SPEED_LIMIT",
    "STARTUP_TARGET_BOUNDS",
    "STUCK_PROGRESS",
    "STUCK_WINDOW_STEPS",
    "BatchState",
    "Checks",
    "EventKind",
    "Log",
    "Mode",
    "P",
    "State",
    "Tables",
    "Trace",
    "Work",
    "build_batch",
]

#: The published script's start-up targets are uniform in [-1, 1]^2.
STARTUP_TARGET_BOUNDS = (-1.0, 1.0, -1.0, 1.0)
#: The Robotarium's ``si_position_controller`` that drives the start-up phase: gain 1 in x and
#: y, the result scaled down to norm 0.15 when larger (no potential field in that phase).
STARTUP_GAIN = 1.0
STARTUP_SPEED_LIMIT = 0.15
#: The published script's barrier certificate: gamma h^3 with gamma = 100 and safety radius 0.17.
ROBOTARIUM_GAMMA = 100.0
ROBOTARIUM_SAFETY_RADIUS = 0.17
#: A robot seeking a goal is "stuck" when its distance to that goal shrank by less than
#: STUCK_PROGRESS over STUCK_WINDOW_STEPS steps with the goal unchanged.
STUCK_WINDOW_STEPS = 300
STUCK_PROGRESS = 0.01
#: Capacity of the per-scenario event buffer; overflow is counted, never silent.
MAX_EVENTS = 4096

# Columns of the running minima ``Checks.acc`` (B, N_ACC): value, step, robot, other robot or
# tree, for the robot pair distance, tree distance, tree gap, arena margin, collision gap.
A_PAIR, A_PAIR_T, A_PAIR_I, A_PAIR_J = 0, 1, 2, 3
A_TREE, A_TREE_T, A_TREE_I, A_TREE_M = 4, 5, 6, 7
A_GAP, A_GAP_T, A_GAP_I, A_GAP_M = 8, 9, 10, 11
A_ARENA, A_ARENA_T, A_ARENA_I = 12, 13, 14
A_COLL, A_COLL_T, A_COLL_I, A_COLL_J = 15, 16, 17, 18
N_ACC = 19


class Mode(enum.IntEnum):
    """Integer codes of ``SimResult.mode``: what a robot does during a step."""

    SEEK = 0
    """Moving toward its assigned burning fire."""
    EXTINGUISH = 1
    """Within the extinguishing range of its assigned burning fire."""
    RETURN = 2
    """Battery below the low threshold: heading for the dock."""
    CHARGE = 3
    """Reached the dock while low and was recharged at the end of this step."""
    IDLE = 4
    """No fire left to fight (or none assigned): holds still."""
    DEPLETED = 5
    """Battery at zero: cannot move."""
    STARTUP = 6
    """The published script's start-up phase toward a random target."""


class EventKind(enum.IntEnum):
    """Codes of the events the kernels log (at the first step a condition holds)."""

    COLLISION = 0      #: Robotarium check: points ahead of two robots closer than the limit
    BOUNDARY = 1       #: robot centre outside checks.bounds
    WHEEL = 2          #: a wheel speed above robots.max_wheel_speed (then capped)
    TREE = 3           #: robot body overlaps a tree body
    LOW_BATTERY = 4    #: battery crossed below energy.low_threshold
    RECHARGE = 5       #: recharged at the dock
    FIRE_OUT = 6       #: a fire's intensity reached fire.threshold
    DEPLETED = 7       #: battery reached zero
    STUCK = 8          #: no progress toward the goal over the stuck window
    BODY_OVERLAP = 9   #: two robot bodies overlap (centre distance < 2 radius)
    FILTER = 10        #: the safety filter returned a status other than optimal
    NON_FINITE_FORCE = 11  #: the APF force is not finite (robot on a pole): held still


class P(enum.IntEnum):
    """Column indices of the packed per-scenario float parameters ``params`` (B, len(P))."""

    K_ATT = 0
    K_REP = 1
    PAIR_RHO0 = 2
    PAIR_OFFSET = 3
    ROBOTS_REPEL = 4
    MAX_SPEED = 5
    DT = 6
    DECAY = 7
    LOW = 8
    RECHARGE_TO = 9
    DIST_COST = 10
    OBS_COST = 11
    EXT_COST = 12
    REDUCTION = 13
    FIRE_THRESHOLD = 14
    PAUSE_WHEN_LOW = 15
    UNICYCLE = 16
    PROJECTION = 17
    MAX_W = 18
    MAX_WHEEL = 19
    WHEEL_RADIUS = 20
    BASE_LENGTH = 21
    COLLISION_DISTANCE = 22
    COLLISION_OFFSET = 23
    CHECK_XMIN = 24
    CHECK_XMAX = 25
    CHECK_YMIN = 26
    CHECK_YMAX = 27
    ROBOT_RADIUS = 28
    DOCK_X = 29
    DOCK_Y = 30
    DOCK_R = 31
    ARENA_XMIN = 32
    ARENA_XMAX = 33
    ARENA_YMIN = 34
    ARENA_YMAX = 35
    OBS_RHO0 = 36
    FIXED_ORDER = 37
    STARTUP_STEPS = 38
    STOP_WHEN_OUT = 39
    STEPS = 40
    STARTUP_GAIN = 41
    STARTUP_LIMIT = 42
    FILTERED = 43
    EXTERNAL_MOTION = 44
    IDLE_AVOID = 45
    NEAREST = 46
    BURN_CURRENT = 47
    ZONES_PRE_STEP = 48
    RECHARGE_AFTER_FIRES = 49
    WHEEL_ROUND_TRIP = 50


@dataclass(eq=False)
class BatchState:
    """Mutable arrays of a running batch (internal; results are frozen copies).

    Attributes are documented by shape: ``positions`` (B, N, 2) robot centres, ``headings``
    (B, N), ``battery`` (B, N), ``intensity`` (B, F), ``assign`` (B, N) fire index or -1,
    ``params`` (B, len(P)), ``rep`` (B, R, 4) static repellers ``(cx, cy, offset, rho0)``,
    ``fires`` (B, F, 3) ``(x, y, radius)``, ``trees`` (B, M, 3) ``(x, y, radius)``,
    ``startup_targets`` (B, N, 2).
    """

    positions: np.ndarray
    headings: np.ndarray
    battery: np.ndarray
    intensity: np.ndarray
    assign: np.ndarray
    params: np.ndarray
    rep: np.ndarray
    fires: np.ndarray
    trees: np.ndarray
    startup_targets: np.ndarray


class Tables(NamedTuple):
    """What the kernels read and never write: ``par`` (B, len(P)), ``rep`` (B, R, 4),
    ``fires`` (B, F, 3), ``trees`` (B, M, 3), ``stargets`` (B, N, 2) (see :class:`BatchState`).

    The kernels take these records (numba accepts named tuples of arrays as arguments), so a
    kernel's parameters name what it touches instead of listing some forty arrays.
    """

    par: np.ndarray
    rep: np.ndarray
    fires: np.ndarray
    trees: np.ndarray
    stargets: np.ndarray


class State(NamedTuple):
    """The mutable state of a running batch, per scenario ``b``.

    ``pos`` (B, N, 2), ``head`` (B, N), ``batt`` (B, N), ``inten`` (B, F), ``assign`` (B, N)
    as in :class:`BatchState`; ``step`` (B,) steps run; ``done``, ``need`` (a re-assignment is
    due in Python) and ``fallback`` (the compiled QP gave no answer) (B,) flags;
    ``prev_avail`` (B, N) and ``prev_burn`` (B, F) the availability the last assignment saw
    (-1: none yet); ``mode`` (B, N) and ``target`` (B, N, 2) of the current step; ``u``
    (B, N, 2) its velocities; ``cps`` (B, N, 2) the control points of the zone tests;
    ``stuck_i`` (B, N) and ``stuck_f`` (B, N, 3) the progress window (start step; distance and
    goal); ``minbatt`` (B, N, 2) lowest battery and its step; ``fire_out`` (B, F) the step
    each fire went out (-1: burning).
    """

    pos: np.ndarray
    head: np.ndarray
    batt: np.ndarray
    inten: np.ndarray
    assign: np.ndarray
    step: np.ndarray
    done: np.ndarray
    need: np.ndarray
    fallback: np.ndarray
    prev_avail: np.ndarray
    prev_burn: np.ndarray
    mode: np.ndarray
    target: np.ndarray
    u: np.ndarray
    cps: np.ndarray
    stuck_i: np.ndarray
    stuck_f: np.ndarray
    minbatt: np.ndarray
    fire_out: np.ndarray


class Checks(NamedTuple):
    """The validity checks' memory: ``flags_pair`` (B, N, N, 2) (collision, overlap),
    ``flags_tree`` (B, N, max(M, 1)), ``flags_robot`` (B, N, 3) (outside the bounds, over the
    wheel cap, non-finite force logged), ``acc`` (B, N_ACC) the running minima (columns
    ``A_*``) and ``min_barrier`` (B, steps + 1)."""

    flags_pair: np.ndarray
    flags_tree: np.ndarray
    flags_robot: np.ndarray
    acc: np.ndarray
    min_barrier: np.ndarray


class Log(NamedTuple):
    """The event log: ``events`` (B, capacity, 4) rows ``(step, kind, a, b)``, ``ev_val``
    (B, capacity) and ``ev_count`` (B,) events logged (overflow counted, not stored)."""

    events: np.ndarray
    ev_val: np.ndarray
    ev_count: np.ndarray


class Trace(NamedTuple):
    """Recorded traces (B, T, ...): T = steps + 1 when recording, else 1 (never written)."""

    pos: np.ndarray
    head: np.ndarray
    cp: np.ndarray
    batt: np.ndarray
    inten: np.ndarray
    mode: np.ndarray
    tgt: np.ndarray


class Work(NamedTuple):
    """Scratch and switches of the kernels: ``kassign`` (B,) whether the kernel re-assigns
    ``nearest-energy`` itself, ``fw``/``iw`` its float and int scratch, ``room`` the events one
    step can log at most, ``record`` whether to fill the :class:`Trace`."""

    kassign: np.ndarray
    fw: tuple
    iw: tuple
    room: int
    record: bool


def _params_row(s: Scenario, memo: dict[tuple, np.ndarray]) -> np.ndarray:
    # Scenarios of one batch usually differ in ``sim`` only (``with_overrides``): the columns
    # of the other tables are filled once per distinct set of objects (ids are stable while
    # the caller holds the scenarios), those of ``sim`` per scenario.
    key = (id(s.potential), id(s.robots), id(s.energy), id(s.fire), id(s.checks), id(s.dock),
           id(s.arena))
    base = memo.get(key)
    if base is None:
        base = memo[key] = _static_params(s)
    row = base.copy()
    sim = s.sim
    row[P.DT] = sim.dt
    row[P.FIXED_ORDER] = float(sim.allocation == "fixed-order")
    row[P.STARTUP_STEPS], row[P.STOP_WHEN_OUT] = sim.startup_steps, float(sim.stop_when_fires_out)
    row[P.STEPS] = sim.steps
    row[P.FILTERED] = float(sim.filter != "none")
    row[P.IDLE_AVOID] = float(sim.idle == "avoid")
    row[P.NEAREST] = float(sim.allocation == "nearest")
    # The published script's scoring rules (docs/scenario.md: fire.burn, sim.zone_test,
    # energy.recharge_order); 0 is the default reading of each.
    row[P.ZONES_PRE_STEP] = float(sim.zone_test == "pre-step")
    return row


def _static_params(s: Scenario) -> np.ndarray:
    """The columns of ``params`` that do not come from ``s.sim``."""
    pot, rob, en, fr, ch = s.potential, s.robots, s.energy, s.fire, s.checks
    row = np.zeros(len(P))
    row[P.K_ATT], row[P.K_REP] = pot.k_att, pot.k_rep
    row[P.PAIR_RHO0] = pot.rho0
    row[P.PAIR_OFFSET] = 2 * rob.radius if pot.distance == "surface" else 0.0
    row[P.ROBOTS_REPEL] = float(pot.robots_repel)
    row[P.MAX_SPEED] = rob.max_speed
    row[P.DECAY], row[P.LOW], row[P.RECHARGE_TO] = (en.decay_per_step, en.low_threshold,
                                                    en.recharge_to)
    row[P.DIST_COST], row[P.OBS_COST], row[P.EXT_COST] = (en.distance_cost, en.obstacle_cost,
                                                          en.extinguish_cost)
    row[P.REDUCTION], row[P.FIRE_THRESHOLD] = fr.reduction_rate, fr.threshold
    row[P.PAUSE_WHEN_LOW] = float(fr.pause_when_any_low)
    row[P.UNICYCLE] = float(rob.dynamics == "unicycle")
    row[P.PROJECTION], row[P.MAX_W] = rob.projection_distance, rob.max_angular_speed
    row[P.MAX_WHEEL], row[P.WHEEL_RADIUS], row[P.BASE_LENGTH] = (
        rob.max_wheel_speed, rob.wheel_radius, rob.base_length)
    row[P.COLLISION_DISTANCE], row[P.COLLISION_OFFSET] = (ch.collision_distance,
                                                          ch.collision_point_offset)
    row[P.CHECK_XMIN:P.CHECK_YMAX + 1] = ch.bounds
    row[P.ROBOT_RADIUS] = rob.radius
    row[P.DOCK_X], row[P.DOCK_Y] = s.dock.center
    row[P.DOCK_R] = s.dock.radius
    row[P.ARENA_XMIN:P.ARENA_YMAX + 1] = s.arena.bounds
    row[P.OBS_RHO0] = pot.rho0
    row[P.STARTUP_GAIN], row[P.STARTUP_LIMIT] = STARTUP_GAIN, STARTUP_SPEED_LIMIT
    # Set by the robotarium engine, which moves the robots itself.
    row[P.EXTERNAL_MOTION] = 0.0
    row[P.BURN_CURRENT] = float(fr.burn == "current")
    row[P.RECHARGE_AFTER_FIRES] = float(en.recharge_order == "after-fires")
    row[P.WHEEL_ROUND_TRIP] = float(rob.wheel_round_trip)
    return row


def _signature(s: Scenario, reps: tuple) -> tuple:
    # What must agree for scenarios to share one batch (array shapes and the loop's control).
    return (s.robots.count, len(s.fires), len(s.trees), len(reps), s.sim.allocation,
            s.sim.filter, s.sim.steps, s.sim.startup_steps, s.sim.stop_when_fires_out,
            s.sim.engine)


def _static_tables(s: Scenario) -> tuple:
    reps = static_repellers(s)
    return (reps,
            [(rep.center[0], rep.center[1], rep.offset, rep.rho0) for rep in reps],
            [(fi.center[0], fi.center[1], fi.radius) for fi in s.fires],
            [(t.center[0], t.center[1], t.radius) for t in s.trees],
            [fi.intensity for fi in s.fires])


def random_draws(s: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Initial headings (N,) and start-up targets (N, 2): listed, or drawn from ``sim.seed``.

    ``robots.headings`` and ``sim.startup_targets`` are used when the scenario lists them.
    Otherwise a second stream of the scenario's seed (``default_rng([seed, 1])``) is used, so
    adding a start-up phase never changes the sampled start positions.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> h, t = random_draws(load_scenario("paper-code"))
    >>> h.shape, t.shape
    ((5,), (5, 2))
    """
    rng = np.random.default_rng([s.sim.seed, 1])
    n = s.robots.count
    headings = rng.uniform(-np.pi, np.pi, n) if s.robots.dynamics == "unicycle" else np.zeros(n)
    xmin, xmax, ymin, ymax = STARTUP_TARGET_BOUNDS
    targets = rng.uniform([xmin, ymin], [xmax, ymax], (n, 2))
    if s.robots.headings is not None and s.robots.dynamics == "unicycle":
        headings = np.array(s.robots.headings, dtype=float)
    if s.sim.startup_targets is not None:
        targets = np.array(s.sim.startup_targets, dtype=float).reshape(n, 2)
    return headings, targets


def build_batch(scenarios: Sequence[Scenario]) -> BatchState:
    """Initial :class:`BatchState` of a batch of structurally equal scenarios.

    Raises
    ------
    InvalidArgument
        If ``scenarios`` is empty, holds something other than a Scenario, or mixes scenarios
        whose robot, fire, tree or repeller counts, allocation, filter or step budget differ.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> st = build_batch([load_scenario("paper")] * 3)
    >>> st.positions.shape, st.rep.shape
    ((3, 5, 2), (3, 2, 4))
    """
    if not isinstance(scenarios, Sequence) or isinstance(scenarios, str) or not scenarios:
        raise InvalidArgument(f"scenarios must be a non-empty sequence of Scenario, "
                              f"got scenarios={scenarios!r:.80}")
    for i, s in enumerate(scenarios):
        if not isinstance(s, Scenario):
            raise InvalidArgument(f"scenarios[{i}] must be a Scenario, got {type(s).__name__}")
    # Scenarios of one batch usually share their tables (``with_overrides`` replaces only
    # ``sim``), so each distinct set of objects is converted once; ids are stable here
    # because ``scenarios`` holds every object for the whole call.
    memo: dict[tuple, tuple] = {}
    row_memo: dict[tuple, np.ndarray] = {}
    tables, rows = [], []
    for s in scenarios:
        key = (id(s.potential), id(s.robots), id(s.fires), id(s.trees))
        if key not in memo:
            memo[key] = _static_tables(s)
        tables.append(memo[key])
        rows.append(_params_row(s, row_memo))
    sig = _signature(scenarios[0], tables[0][0])
    for i, (s, tab) in enumerate(zip(scenarios, tables, strict=True)):
        if _signature(s, tab[0]) != sig:
            raise InvalidArgument(
                f"scenarios[{i}] cannot share a batch with scenarios[0]: (robots, fires, trees, "
                f"repellers, allocation, filter, steps, startup, stop, engine) = "
                f"{_signature(s, tab[0])} vs {sig}")
    b = len(scenarios)
    n, f, m, r = sig[0], sig[1], sig[2], sig[3]
    headings, targets = np.zeros((b, n)), np.zeros((b, n, 2))
    for k, s in enumerate(scenarios):
        # Headings matter only to unicycles and targets only to a start-up phase; the draw
        # is skipped otherwise (it would not change the run, only cost time).
        if s.robots.dynamics == "unicycle" or s.sim.startup_steps > 0:
            headings[k], targets[k] = random_draws(s)
    return BatchState(
        positions=np.array([initial_positions(s) for s in scenarios], dtype=float),
        headings=headings,
        battery=np.array([s.robots.battery for s in scenarios], dtype=float),
        intensity=np.array([t[4] for t in tables], dtype=float).reshape(b, f),
        assign=np.full((b, n), -1, dtype=np.int64),
        params=np.array(rows),
        rep=np.array([t[1] for t in tables], dtype=float).reshape(b, r, 4),
        fires=np.array([t[2] for t in tables], dtype=float).reshape(b, f, 3),
        trees=np.array([t[3] for t in tables], dtype=float).reshape(b, m, 3),
        startup_targets=targets)
