"""Figure data: the arrays behind every report figure, computed from scenarios and the audit.

This module owns *what* a figure shows: the potential and its negative gradient on a grid, the
critical points the equilibria subsystem certified, basins of attraction, one simulated run per
scenario, and replays of trajectory counterexamples.  It must not draw anything
(:mod:`apfcheck.report.figures.plots` does) and must not decide verdicts.

The equilibria and simulator subsystems may be absent from a build.  Every function that needs
one returns :class:`Unavailable` with the reason instead of raising, so the report can say which
figure is missing and why, rather than silently leaving it out.

Optional APIs used, by exact name:

- ``apfcheck.equilibria.find_critical_points(scenario, goal)`` -> ``.critical_points`` with
  ``.point``, ``.type``, ``.certified`` (and ``.complete`` on the report)
- ``apfcheck.equilibria.basins(scenario, goal, n=...)`` -> ``.x``, ``.y``, a label per start
  and the fraction of starts reaching the goal
- ``apfcheck.sim.simulate(scenario, *, steps=None, seed=None, filter=None, record=True)`` ->
  ``.positions`` (T+1, N, 2), ``.battery`` (T+1, N), ``.fire_intensity`` (T+1, F),
  ``.min_barrier`` (T+1,), ``.events``
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from apfcheck.claims.verdict import Status
from apfcheck.errors import InvalidArgument, SafetyTimeLimit, safety_stop_reason
from apfcheck.timelimit import alarm

if TYPE_CHECKING:
    from apfcheck.claims import AuditResult
    from apfcheck.scenario import Scenario

__all__ = [
    "CRITICAL_TYPES",
    "FIGURE_TIMEOUT_S",
    "BasinData",
    "Counterexample",
    "CriticalPointMark",
    "CriticalPoints",
    "FieldData",
    "SceneLayout",
    "SimData",
    "Unavailable",
    "basin_data",
    "counterexamples",
    "critical_points",
    "default_goal",
    "equilibria_data",
    "field_data",
    "optional_api",
    "scene_layout",
    "sim_data",
]

#: Types a critical point can have (the equilibria JSON, docs/json.md).
CRITICAL_TYPES = ("minimum", "saddle", "maximum", "degenerate", "undecided")

#: Safety time limit of one optional computation (a certification, a simulation) made only to
#: draw a figure.  Every such computation is bounded by work (grid size, boxes, steps); this
#: sits far above what it needs (the slowest, the paper-code basins, takes about 40 s on an
#: idle core).  When it fires, :class:`~apfcheck.errors.SafetyTimeLimit` is raised and no
#: report is written, so a figure never depends on how busy the machine was.
FIGURE_TIMEOUT_S = 900.0


class _FigureTimeout(Exception):
    pass


@dataclass(frozen=True)
class Unavailable:
    """Why the data of a figure could not be computed.

    Examples
    --------
    >>> Unavailable("apfcheck.sim is not part of this build").reason
    'apfcheck.sim is not part of this build'
    """

    reason: str


@dataclass(frozen=True)
class SceneLayout:
    """The static scene drawn under every map: arena, trees, fires, dock, influence circles.

    Parameters
    ----------
    bounds
        ``(xmin, xmax, ymin, ymax)`` of the arena.
    trees, fires
        ``(x, y, radius)`` per tree body and per fire's extinguishing range.
    dock
        ``(x, y, radius)``.
    influence
        ``(x, y, rho0)`` per static repeller of the potential (a fire repels once per rho0).
    """

    bounds: tuple[float, float, float, float]
    trees: tuple[tuple[float, float, float], ...]
    fires: tuple[tuple[float, float, float], ...]
    dock: tuple[float, float, float]
    influence: tuple[tuple[float, float, float], ...]


@dataclass(frozen=True)
class FieldData:
    """U and -grad U of one robot on a regular grid, for one goal.

    Parameters
    ----------
    x, y
        Grid coordinates, shapes ``(nx,)`` and ``(ny,)``.
    U
        Potential, shape ``(ny, nx)`` (row ``j`` is ``y[j]``); ``nan`` where not free.
    force
        ``-grad U``, shape ``(ny, nx, 2)``; ``nan`` where not free.
    free
        Shape ``(ny, nx)``: outside every tree body and finite.
    goal, goal_label
        The goal and how it was chosen (``fire 1``, ``dock``).
    """

    x: np.ndarray
    y: np.ndarray
    U: np.ndarray
    force: np.ndarray
    free: np.ndarray
    goal: tuple[float, float]
    goal_label: str


@dataclass(frozen=True)
class CriticalPointMark:
    """One critical point to mark on a map."""

    point: tuple[float, float]
    type: str
    certified: bool


@dataclass(frozen=True)
class CriticalPoints:
    """The critical points of U for one goal, as the equilibria subsystem reported them.

    ``complete`` is the report's completeness flag (None when it has none).
    """

    points: tuple[CriticalPointMark, ...]
    complete: bool | None


@dataclass(frozen=True)
class BasinData:
    """Basins of attraction on a grid of starts.

    Parameters
    ----------
    x, y
        Start coordinates, shapes ``(nx,)`` and ``(ny,)``.
    labels
        Integer label per start, shape ``(ny, nx)``; negative means "no label".
    fraction_to_goal
        Fraction of starts that reach the goal, or None if not reported.
    goal
        The goal the basins were computed for.
    """

    x: np.ndarray
    y: np.ndarray
    labels: np.ndarray
    fraction_to_goal: float | None
    goal: tuple[float, float]


@dataclass(frozen=True)
class SimData:
    """The traces of one simulated run.

    Parameters
    ----------
    positions
        Shape ``(T+1, N, 2)``.
    battery
        Shape ``(T+1, N)``.
    fire_intensity
        Shape ``(T+1, F)``.
    min_barrier
        Shape ``(T+1,)``, or None when the run reported no barrier values.
    dt
        Time step, to label time axes.
    low_threshold, fire_threshold
        Battery level that sends a robot to the dock; intensity at which a fire is out.
    events
        Number of events the run reported (infeasible QPs, collisions, ...), or None.
    """

    positions: np.ndarray
    battery: np.ndarray
    fire_intensity: np.ndarray
    min_barrier: np.ndarray | None
    dt: float
    low_threshold: float
    fire_threshold: float
    events: int | None


@dataclass(frozen=True)
class Counterexample:
    """A REFUTED result whose witness is a trajectory, replayed from its scenario TOML.

    Parameters
    ----------
    claim_id, scenario
        The claim and the audit scenario it was refuted on.
    corrected
        Whether the witness belongs to the corrected statement.
    step, robots
        The witness's step and robot indices.
    layout
        The scene of the witness's own scenario.
    sim
        The replay up to ``step``, or why it could not be replayed.
    """

    claim_id: str
    scenario: str
    corrected: bool
    step: int
    robots: tuple[int, ...]
    layout: SceneLayout | Unavailable
    sim: SimData | Unavailable


def optional_api(module: str, name: str) -> Callable[..., Any] | Unavailable:
    """Return ``module.name`` if that subsystem is installed, else why it is not.

    Examples
    --------
    >>> optional_api("apfcheck.no_such_subsystem", "f")
    Unavailable(reason='apfcheck.no_such_subsystem is not part of this build')
    >>> callable(optional_api("apfcheck.scenario", "load_scenario"))
    True
    """
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name is not None and module.startswith(exc.name):
            return Unavailable(f"{module} is not part of this build")
        return Unavailable(f"{module} failed to import: {_describe(exc)}")
    except Exception as exc:
        return Unavailable(f"{module} failed to import: {_describe(exc)}")
    fn = getattr(mod, name, None)
    if not callable(fn):
        return Unavailable(f"{module} has no function {name}()")
    return fn


def scene_layout(scenario: Scenario) -> SceneLayout:
    """The static scene of ``scenario``.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> layout = scene_layout(load_scenario("paper-code"))
    >>> len(layout.trees), len(layout.fires), len(layout.influence)
    (3, 3, 9)
    """
    from apfcheck.potential import static_repellers

    return SceneLayout(
        bounds=tuple(float(b) for b in scenario.arena.bounds),  # type: ignore[arg-type]
        trees=tuple((*map(float, t.center), float(t.radius)) for t in scenario.trees),
        fires=tuple((*map(float, f.center), float(f.radius)) for f in scenario.fires),
        dock=(*map(float, scenario.dock.center), float(scenario.dock.radius)),
        influence=tuple(
            (float(r.center[0]), float(r.center[1]), float(r.rho0))
            for r in static_repellers(scenario)
        ),
    )


def default_goal(scenario: Scenario) -> tuple[tuple[float, float], str]:
    """The goal the paper's figures use: the first fire, else the dock.

    These are the points ``apfcheck.equilibria.resolve_goal`` names ``fire:1`` and ``dock``;
    they are read off the scenario here so that choosing a goal never imports the equilibria
    subsystem (see :func:`equilibria_data`).

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> default_goal(load_scenario("paper"))
    ((-0.8, 0.5), 'fire 1')
    """
    if scenario.fires:
        center, label = scenario.fires[0].center, "fire 1"
    else:
        center, label = scenario.dock.center, "dock"
    return (float(center[0]), float(center[1])), label


def equilibria_data(scenario: Scenario, goal: Sequence[float], *, basin_grid: int = 41,
                    timeout_s: float = FIGURE_TIMEOUT_S
                    ) -> tuple[CriticalPoints | Unavailable, BasinData | Unavailable]:
    """Critical points and basins for ``goal``; the basins reuse the certified report.

    codac's rounding mode stays inside :mod:`apfcheck.equilibria` (see its ``_codac`` module),
    so this runs in the report's own process.

    Parameters
    ----------
    scenario, goal
        As in :func:`critical_points`.
    basin_grid
        Starts per axis for :func:`basin_data`.
    timeout_s
        Wall-clock limit of each computation.
    """
    report = _equilibrium_report(scenario, goal, timeout_s=timeout_s)
    shared = None if isinstance(report, Unavailable) else report
    return (_marks(report),
            basin_data(scenario, goal, n=basin_grid, timeout_s=timeout_s, report=shared))


def field_data(
    scenario: Scenario, goal: Sequence[float], *, goal_label: str = "goal", n: int = 101
) -> FieldData:
    """U and -grad U on an ``n`` x ``n`` grid over the arena.

    Computed from :attr:`PotentialModel.numpy <apfcheck.potential.PotentialModel.numpy>`,
    which is compiled from the SymPy expression, so the figure shows the same field every
    claim checks.

    Parameters
    ----------
    scenario
        The scenario (its static repellers shape U).
    goal
        ``(x, y)`` of the goal.
    goal_label
        How the goal is named in captions.
    n
        Grid points per axis, at least 5.

    Raises
    ------
    InvalidArgument
        If ``n`` or ``goal`` is invalid.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> f = field_data(load_scenario("paper"), (-0.8, 0.5), n=11)
    >>> f.U.shape, f.force.shape, bool(f.free.any())
    ((11, 11), (11, 11, 2), True)
    """
    if not isinstance(n, int) or isinstance(n, bool) or n < 5:
        raise InvalidArgument(f"n must be an int >= 5, got n={n!r}")
    goal_xy = _pair(goal, "goal")
    from apfcheck.potential import PotentialModel

    xmin, xmax, ymin, ymax = scenario.arena.bounds
    x = np.linspace(xmin, xmax, n)
    y = np.linspace(ymin, ymax, n)
    q = np.stack(np.meshgrid(x, y), axis=-1)  # (ny, nx, 2)
    numeric = PotentialModel.from_scenario(scenario).numpy
    U = numeric.value(q, np.asarray(goal_xy))
    force = -numeric.gradient(q, np.asarray(goal_xy))
    free = np.isfinite(U) & np.isfinite(force).all(axis=-1)
    for tree in scenario.trees:
        # Inside a trunk the field is meaningless for a robot; the paper's figures leave it out.
        cx, cy = tree.center
        free &= np.hypot(q[..., 0] - cx, q[..., 1] - cy) > tree.radius
    U = np.where(free, U, np.nan)
    force = np.where(free[..., None], force, np.nan)
    return FieldData(x, y, U, force, free, goal_xy, goal_label)


def critical_points(scenario: Scenario, goal: Sequence[float], *,
                    timeout_s: float = FIGURE_TIMEOUT_S) -> CriticalPoints | Unavailable:
    """The critical points ``apfcheck.equilibria.find_critical_points`` reports for ``goal``.

    ``timeout_s`` bounds the search (enforced from the main thread only).

    Returns
    -------
    CriticalPoints or Unavailable
        Unavailable when the subsystem is absent, raises, or returns something without
        ``critical_points``.
    """
    return _marks(_equilibrium_report(scenario, goal, timeout_s=timeout_s))


def _equilibrium_report(scenario: Scenario, goal: Sequence[float], *, timeout_s: float) -> Any:
    """The subsystem's own report object, or Unavailable."""
    find = optional_api("apfcheck.equilibria", "find_critical_points")
    if isinstance(find, Unavailable):
        return find
    # A figure only needs the interval certification; the 50-digit re-validation is what a
    # claim relies on, and it would double the cost of every report.
    try:
        with alarm(timeout_s, _FigureTimeout):  # main thread only; else no limit
            return find(scenario, tuple(goal), revalidate=False)
    except _FigureTimeout:
        raise SafetyTimeLimit(
            f"figure data: find_critical_points {safety_stop_reason(timeout_s)}") from None
    except Exception as exc:
        return Unavailable(f"find_critical_points raised {_describe(exc)}")


def _marks(report: Any) -> CriticalPoints | Unavailable:
    if isinstance(report, Unavailable):
        return report
    marks = []
    try:
        for cp in report.critical_points:
            kind = str(cp.type)
            marks.append(CriticalPointMark(
                point=_pair(cp.point, "critical point"),
                type=kind if kind in CRITICAL_TYPES else "undecided",
                certified=bool(cp.certified),
            ))
    except InvalidArgument as exc:
        return Unavailable(f"find_critical_points returned an unreadable point: {exc}")
    return CriticalPoints(tuple(marks), bool(report.complete))


def basin_data(scenario: Scenario, goal: Sequence[float], *, n: int = 61,
               timeout_s: float = FIGURE_TIMEOUT_S, report: Any = None
               ) -> BasinData | Unavailable:
    """Basins of attraction from ``apfcheck.equilibria.basins(scenario, goal, n=n)``.

    ``report``, the subsystem's critical-point report for this goal (None: ``basins`` finds
    them), is passed on so the critical points are not searched for twice.
    """
    compute = optional_api("apfcheck.equilibria.basins", "basins")
    if isinstance(compute, Unavailable):
        return compute
    try:
        with alarm(timeout_s, _FigureTimeout):
            result = compute(scenario, tuple(goal), n=n, report=report)
    except _FigureTimeout:
        raise SafetyTimeLimit(f"figure data: basins {safety_stop_reason(timeout_s)}") from None
    except Exception as exc:
        return Unavailable(f"basins raised {_describe(exc)}")
    x, y = np.asarray(result.x, float), np.asarray(result.y, float)
    labels = np.asarray(result.labels)
    if x.ndim == 2:  # meshgrid form
        x, y = x[0, :], y[:, 0]
    if labels.shape != (y.size, x.size):
        return Unavailable(
            f"basins returned labels of shape {labels.shape}, expected {(y.size, x.size)}"
        )
    return BasinData(x, y, labels.astype(int), float(result.goal_fraction), _pair(goal, "goal"))


def sim_data(scenario: Scenario, *, steps: int | None = None,
             timeout_s: float = FIGURE_TIMEOUT_S) -> SimData | Unavailable:
    """One recorded run of ``scenario`` from ``apfcheck.sim.simulate``.

    Parameters
    ----------
    scenario
        The scenario; its own seed, filter and horizon are used.
    steps
        Horizon override (a counterexample is replayed only up to its step).
    timeout_s
        Wall-clock limit of the run (enforced from the main thread only).
    """
    simulate = optional_api("apfcheck.sim", "simulate")
    if isinstance(simulate, Unavailable):
        return simulate
    try:
        with alarm(timeout_s, _FigureTimeout):
            result = simulate(scenario, steps=steps, record=True)
    except _FigureTimeout:
        raise SafetyTimeLimit(f"figure data: simulate {safety_stop_reason(timeout_s)}") from None
    except Exception as exc:
        return Unavailable(f"simulate raised {_describe(exc)}")
    positions = np.asarray(result.positions, dtype=float)
    battery = np.asarray(result.battery, dtype=float)
    intensity = np.asarray(result.fire_intensity, dtype=float)
    raw_barrier = result.min_barrier
    n_robots, n_fires = scenario.robots.count, len(scenario.fires)
    if positions.ndim != 3 or positions.shape[1:] != (n_robots, 2):
        return Unavailable(f"simulate returned positions of shape {positions.shape}, "
                           f"expected (T+1, {n_robots}, 2)")
    frames = positions.shape[0]
    if battery.shape != (frames, n_robots):
        return Unavailable(f"simulate returned battery of shape {battery.shape}, "
                           f"expected {(frames, n_robots)}")
    if intensity.shape != (frames, n_fires):
        return Unavailable(f"simulate returned fire_intensity of shape {intensity.shape}, "
                           f"expected {(frames, n_fires)}")
    barrier = None
    if raw_barrier is not None:
        barrier = np.asarray(raw_barrier, dtype=float)
        if barrier.shape != (frames,):
            return Unavailable(f"simulate returned min_barrier of shape {barrier.shape}, "
                               f"expected ({frames},)")
        if not np.isfinite(barrier).any():
            barrier = None
    return SimData(positions, battery, intensity, barrier, float(scenario.sim.dt),
                   float(scenario.energy.low_threshold), float(scenario.fire.threshold),
                   len(result.events))


def counterexamples(audit: AuditResult) -> tuple[Counterexample, ...]:
    """Every REFUTED trajectory witness of ``audit``, replayed from its scenario TOML.

    The witness's own TOML is replayed (not the audit's scenario), because a shrunk
    counterexample is a scenario of its own.
    """
    out = []
    for outcome in audit.claims:
        for result in outcome.results:
            candidates = [(result.status, result.witness, False)]
            if result.corrected is not None:
                candidates.append((result.corrected.status, result.corrected.witness, True))
            for status, witness, corrected in candidates:
                if status is not Status.REFUTED or witness is None:
                    continue
                if witness.kind != "trajectory":
                    continue
                out.append(_replay(outcome.spec.id, result.scenario, corrected, witness.data))
    return tuple(out)


def _replay(claim_id: str, scenario_name: str, corrected: bool,
            data: Mapping[str, Any]) -> Counterexample:
    from apfcheck.scenario import loads_scenario

    try:
        step = int(data["step"])
    except (TypeError, ValueError):
        step = 0
    robots_raw = data.get("robots")
    robots = tuple(int(r) for r in robots_raw) if isinstance(robots_raw, list | tuple) else ()
    try:
        scenario = loads_scenario(str(data["scenario_toml"]))
    except Exception as exc:
        reason = Unavailable(f"the witness's scenario TOML does not load: {_describe(exc)}")
        return Counterexample(claim_id, scenario_name, corrected, step, robots, reason, reason)
    sim = sim_data(scenario, steps=max(step, 1))
    return Counterexample(claim_id, scenario_name, corrected, step, robots,
                          scene_layout(scenario), sim)


def _pair(value: Any, what: str) -> tuple[float, float]:
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidArgument(f"{what} must be (x, y), got {value!r}") from None
    if arr.shape != (2,) or not np.isfinite(arr).all():
        raise InvalidArgument(f"{what} must be two finite numbers, got {value!r}")
    return float(arr[0]), float(arr[1])


def _describe(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__
