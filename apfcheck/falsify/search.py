"""Counterexample search with shrinking, and the TOML writer that makes it replayable.

:func:`falsify` asks Hypothesis for a scenario (drawn by :mod:`apfcheck.falsify.strategies`)
on which a monitor's margin is negative, lets Hypothesis shrink it to a minimal one, and returns
it with its TOML text.  Simulating that TOML (``apfcheck simulate --scenario FILE``) gives the
same run bit for bit, because the starts are written out and the simulator is deterministic.
"""

from __future__ import annotations

import dataclasses
import math
import random
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from apfcheck.errors import InvalidArgument
from apfcheck.falsify.strategies import scenarios as scenario_strategy
from apfcheck.falsify.strategies import validate_gain_bounds
from apfcheck.scenario import Scenario, derive, dumps_scenario
from apfcheck.scenario.model import Assumption
from apfcheck.sim import simulate
from apfcheck.sim.monitors import MONITORS, MonitorResult

__all__ = ["PROPERTIES", "PROPERTY_TEXT", "Counterexample", "FalsifyResult", "ProgressCallback",
           "describe_property", "falsify", "write_counterexample"]

#: Property names ``apfcheck falsify --property`` accepts, each a monitor of
#: :mod:`apfcheck.sim.monitors`.
PROPERTIES: Mapping[str, Callable] = MONITORS

#: Each property in words, with the margin that violates it.  A margin of exactly 0 (robots
#: touching, a robot on the boundary) is *not* a violation, except where the property is
#: defined with ``<=``: the battery is violated when it reaches 0.
PROPERTY_TEXT: Mapping[str, tuple[str, str]] = {
    "robot_overlap": ("robot bodies never overlap (centre distance - 2 r)", "< 0"),
    "collision": ("the Robotarium check points of two robots never come within "
                  "checks.collision_distance", "< 0"),
    "tree_entry": ("no robot body enters a tree body (surface gap)", "< 0"),
    "battery": ("the battery never runs flat: violated when the minimum level is <= 0",
                "<= 0"),
    "arena": ("robot centres stay inside arena.bounds (distance to the nearest side)", "< 0"),
    "fires_out": ("every fire is out by the end of the run (steps to spare)", "< 0"),
    "dock_within": ("every low robot is recharged within K steps (K - longest delay)", "< 0"),
    "stuck": ("no robot seeking a goal stops making progress (progress - required)", "< 0"),
    "robotarium_errors": ("no Robotarium error: no collision, boundary or actuator event "
                          "(minus the number of errors)", "< 0"),
}

#: ``progress(tried, max_examples, best_margin)``: called after every simulated scenario;
#: ``tried`` exceeds ``max_examples`` while Hypothesis shrinks a counterexample.
ProgressCallback = Callable[[int, int, float], None]


def describe_property(name: str) -> str:
    """The property in words and the margin that violates it.

    Examples
    --------
    >>> describe_property("tree_entry")
    'tree_entry: no robot body enters a tree body (surface gap); violated when margin < 0'
    """
    text, bad = PROPERTY_TEXT[name]
    return f"{name}: {text}; violated when margin {bad}"


@dataclass(frozen=True)
class Counterexample:
    """A minimal scenario on which a property fails, and the monitor's verdict on it."""

    scenario: Scenario
    toml: str
    monitor: MonitorResult


@dataclass(frozen=True)
class FalsifyResult:
    """Outcome of :func:`falsify`.

    ``counterexample`` is None when the search found nothing, which does not show that no
    counterexample exists: ``examples`` says how hard it looked.
    """

    property: str
    base: str
    examples: int
    seed: int
    vary: tuple[str, ...]
    counterexample: Counterexample | None
    gain_bounds: Mapping[str, tuple[float, float]] = dataclasses.field(default_factory=dict)
    """The bounds gains were drawn in (empty unless ``"gains"`` was varied)."""

    @property
    def found(self) -> bool:
        """Whether a counterexample was found."""
        return self.counterexample is not None


def falsify(property: str, base: Scenario, *, max_examples: int = 50, seed: int = 0,
            steps: int | None = None, vary: Iterable[str] = ("starts", "battery"),
            engine: str | None = None,
            gain_bounds: Mapping[str, tuple[float, float]] | None = None,
            progress: ProgressCallback | None = None) -> FalsifyResult:
    """Search for a scenario near ``base`` that violates ``property``; shrink it.

    Parameters
    ----------
    property
        A key of :data:`PROPERTIES` (``tree_entry``, ``robot_overlap``, ...).
    base
        Scenario to perturb.
    max_examples
        Hypothesis's budget of generated scenarios (shrinking comes on top).
    seed
        Seed of the search, so the same call finds the same counterexample.  (Hypothesis
        also biases its draws with constants found in the Python modules loaded at the time,
        so the same call from a process that imported other code may draw differently;
        ``apfcheck falsify`` always loads the same modules and replays exactly.)
    steps
        Override the main-loop steps of every drawn scenario (kept in its TOML).
    vary
        What to vary, see :data:`apfcheck.falsify.strategies.VARY`.
    engine
        Override ``sim.engine`` of the base (kept in every drawn scenario's TOML, so the
        counterexample replays on the same engine).
    gain_bounds
        ``{gain: (lo, hi)}`` for ``"gains"``; gains not listed stay within
        :func:`~apfcheck.falsify.strategies.default_gain_bounds` (half to twice the base).
    progress
        See :data:`ProgressCallback`.

    Examples
    --------
    >>> import dataclasses
    >>> from apfcheck.scenario import load_scenario
    >>> s = load_scenario("paper")
    >>> bad = dataclasses.replace(s, sim=dataclasses.replace(s.sim, dt=6.0))
    >>> res = falsify("tree_entry", bad, max_examples=20, steps=30)
    >>> res.found, res.counterexample.monitor.margin < 0
    (True, True)
    """
    from hypothesis import HealthCheck, Phase, find, settings
    from hypothesis.errors import NoSuchExample

    if property not in PROPERTIES:
        raise InvalidArgument(f"property must be one of {', '.join(PROPERTIES)}, "
                              f"got property={property!r}")
    if isinstance(max_examples, bool) or not isinstance(max_examples, int) or max_examples < 1:
        raise InvalidArgument(f"max_examples must be a positive int, got "
                              f"max_examples={max_examples!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InvalidArgument(f"seed must be a non-negative int, got seed={seed!r}")
    if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int) or steps < 1):
        raise InvalidArgument(f"steps must be a positive int, got steps={steps!r}")
    if progress is not None and not callable(progress):
        raise InvalidArgument(f"progress must be callable or None, got progress={progress!r}")
    vary = tuple(vary)
    bounds = validate_gain_bounds(gain_bounds, base) if "gains" in vary else {}
    if steps is not None or engine is not None:
        from apfcheck.sim.loop import with_overrides

        base = with_overrides(base, steps=steps, engine=engine)
    monitor = PROPERTIES[property]
    strategy = scenario_strategy(base, vary=vary, gain_bounds=gain_bounds)
    tried, best = 0, math.inf

    def violated(s: Scenario) -> bool:
        nonlocal tried, best
        m = monitor(simulate(s, record=False))
        tried += 1
        best = min(best, m.margin)
        if progress is not None:
            progress(tried, max_examples, best)
        return not m.holds

    config = settings(max_examples=max_examples, database=None, deadline=None,
                      phases=(Phase.generate, Phase.shrink),
                      suppress_health_check=list(HealthCheck))
    try:
        found = find(strategy, violated, settings=config, random=random.Random(seed))
    except NoSuchExample:
        return FalsifyResult(property, base.name, max_examples, seed, vary, None, bounds)
    declared = [f"{g} in [{lo:g}, {hi:g}]" for g, (lo, hi) in bounds.items()]
    found = derive(found, {
        "name": f"{base.name}-counterexample-{property}",
        "description": f"Shrunk counterexample to {property!r} found by apfcheck falsify from "
        f"{base.name!r} (seed {seed}).",
        # Falsifying a counterexample again replaces its record: assumption ids are unique.
        "assumptions": (*(a for a in found.assumptions if a.id != "falsify-variation"),
                        Assumption(
            id="falsify-variation",
            text=f"apfcheck falsify varied {', '.join(vary)}"
            + (f" with gains drawn within {', '.join(declared)}" if declared else "")
            + f"; {describe_property(property)}."))})
    toml = dumps_scenario(found)
    result = monitor(simulate(found, record=False))
    return FalsifyResult(property, base.name, max_examples, seed, vary,
                         Counterexample(found, toml, result), bounds)


def write_counterexample(result: FalsifyResult, out_dir: str | Path) -> Path:
    """Write the counterexample TOML to ``out_dir`` atomically; return its path.

    Raises
    ------
    InvalidArgument
        If there is no counterexample or ``out_dir`` cannot be created.
    """
    from apfcheck.sim.commands import write_atomic

    if not result.found:
        raise InvalidArgument("no counterexample to write: the search found none")
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InvalidArgument(f"--out: cannot create folder {str(out)!r}: {exc.strerror}") from None
    path = out / f"counterexample-{result.property}.toml"
    write_atomic(path, result.counterexample.toml.encode("utf-8"))
    return path
