"""Typed evidence payloads: the shapes several claims put in a verdict's evidence or witness.

Each payload is a frozen dataclass whose ``to_json_dict()`` is the exact mapping the report
records.  :class:`~apfcheck.claims.Verdict` and :class:`~apfcheck.claims.Witness` accept a
payload wherever they accept a mapping (also nested in evidence) and store its
``to_json_dict()``, so the report code only ever sees plain mappings.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import KW_ONLY, dataclass, field
from typing import Any

from apfcheck.errors import InvalidArgument

__all__ = ["CertifiedPoint", "EpisodeBudget", "TrajectoryWitness", "plain"]


def _check(ok: bool, what: str, value: Any) -> None:
    if not ok:
        raise InvalidArgument(f"{what}, got {value!r}")


def _is_int(value: Any, low: int = 0) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= low


@dataclass(frozen=True)
class CertifiedPoint:
    """A certified critical point (or ring of critical points) of U for one goal.

    Parameters
    ----------
    type
        ``"minimum"``, ``"saddle"``, ``"maximum"``...: the type the interval Hessian proves.
    point
        Its position ``(x, y)``.
    U
        The potential there.
    certified, revalidated
        Whether the Krawczyk box holds exactly one zero, and whether the mpmath re-check
        confirmed it (None when it was not run).
    enclosure
        The Krawczyk box ``((x_lo, x_hi), (y_lo, y_hi))``.
    hessian_eigenvalues
        Eigenvalues of the Hessian at ``point``.
    on_switching_circle
        Whether ``point`` lies on a switching circle rho = rho0 (U is not C2 there).
    ring
        ``{"center", "radius", "radius_enclosure"}`` for a ring of critical points, else None.
    goal, goal_spec
        The goal's position and its label (``"fire:1"``, ``"dock"``); either may be None.

    Examples
    --------
    >>> p = CertifiedPoint("saddle", (1.0, 2.0), 3.5, certified=True, revalidated=True,
    ...                    enclosure=((0.9, 1.1), (1.9, 2.1)), goal_spec="fire:1")
    >>> p.to_json_dict()
    {'goal': 'fire:1', 'type': 'saddle', 'point': [1.0, 2.0], 'certified': True, \
'revalidated': True, 'U': 3.5}
    >>> CertifiedPoint("saddle", (1.0,), 3.5, certified=True, revalidated=None)
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: point must be two finite numbers, got (1.0,)
    """

    type: str
    point: tuple[float, float]
    U: float
    _: KW_ONLY
    certified: bool
    revalidated: bool | None
    enclosure: tuple[tuple[float, float], tuple[float, float]] | None = None
    hessian_eigenvalues: tuple[float, ...] = ()
    on_switching_circle: bool = False
    ring: Mapping[str, Any] | None = None
    goal: tuple[float, float] | None = None
    goal_spec: str | None = None

    def __post_init__(self) -> None:
        _check(isinstance(self.type, str) and bool(self.type), "type must be a non-empty str",
               self.type)
        _check(len(self.point) == 2 and all(math.isfinite(v) for v in self.point),
               "point must be two finite numbers", self.point)
        _check(isinstance(self.certified, bool), "certified must be a bool", self.certified)
        _check(self.revalidated is None or isinstance(self.revalidated, bool),
               "revalidated must be a bool or None", self.revalidated)
        _check(self.enclosure is None or (len(self.enclosure) == 2 and all(
            len(side) == 2 and side[0] <= side[1] for side in self.enclosure)),
            "enclosure must be two intervals (lo, hi) with lo <= hi", self.enclosure)
        _check(self.ring is None or {"center", "radius", "radius_enclosure"} <= set(self.ring),
               "ring must have center, radius and radius_enclosure", self.ring)

    @classmethod
    def of(cls, cp: Any, *, goal: Sequence[float] | None = None,
           goal_spec: str | None = None) -> CertifiedPoint:
        """The payload of ``cp``, an :class:`apfcheck.equilibria.certify.CriticalPoint`."""
        ring = None if cp.ring is None else {"center": list(cp.ring.center),
                                             "radius": cp.ring.radius,
                                             "radius_enclosure": list(cp.ring.radius_enclosure)}
        return cls(cp.type, tuple(cp.point), cp.U, certified=cp.certified,
                   revalidated=cp.revalidated, enclosure=tuple(map(tuple, cp.enclosure)),
                   hessian_eigenvalues=tuple(cp.hessian_eigenvalues),
                   on_switching_circle=cp.on_switching_circle, ring=ring,
                   goal=None if goal is None else tuple(goal), goal_spec=goal_spec)

    def to_json_dict(self) -> dict[str, Any]:
        """The evidence summary: ``goal`` (its label, when known), ``type``, ``point``
        (rounded to 1e-9), ``certified``, ``revalidated``, ``U``, and for a ring
        ``ring_radius`` and ``ring_center``."""
        out: dict[str, Any] = {} if self.goal_spec is None else {"goal": self.goal_spec}
        out |= {"type": self.type, "point": [round(self.point[0], 9), round(self.point[1], 9)],
                "certified": self.certified, "revalidated": self.revalidated, "U": self.U}
        if self.ring is not None:
            out["ring_radius"] = self.ring["radius"]
            out["ring_center"] = list(self.ring["center"])
        return out

    def witness_data(self) -> dict[str, Any]:
        """The data of a ``critical_point`` witness: ``point``, ``goal`` (its position),
        ``type``, ``enclosure``, ``goal_spec``, ``hessian_eigenvalues``,
        ``on_switching_circle`` and, for a ring, ``ring``.

        Raises
        ------
        InvalidArgument
            If ``goal`` or ``enclosure`` is unknown.
        """
        _check(self.goal is not None and self.enclosure is not None,
               "a critical_point witness needs goal and enclosure", self)
        data: dict[str, Any] = {
            "point": list(self.point), "goal": list(self.goal), "type": self.type,
            "enclosure": [list(side) for side in self.enclosure], "goal_spec": self.goal_spec,
            "hessian_eigenvalues": list(self.hessian_eigenvalues),
            "on_switching_circle": self.on_switching_circle}
        return data if self.ring is None else {**data, "ring": dict(self.ring)}


@dataclass(frozen=True)
class TrajectoryWitness:
    """A simulated trajectory that violates a claim at one step, for a ``trajectory`` witness.

    Parameters
    ----------
    scenario_toml
        The scenario file the trajectory replays from (starts written out).
    step
        The step of the violation.
    robots
        The robots involved (0-based).
    extra
        Claim-specific fields (a tree, a fire, a barrier value...), recorded after ``robots``.
    finder_positions
        Robot positions at ``step`` in the finder's run, when it recorded them.
    finder_step, finder_value
        The step and value the finder measured; recorded when ``finder_step`` is not None.
    replay
        The independent replay's measurement: ``{"replay_value", "replay_step",
        "replay_tolerance", "chaotic"}``; None before the replay ran.

    Examples
    --------
    >>> w = TrajectoryWitness("[sim]\\n", 12, (0, 2), extra={"tree": 1})
    >>> w.to_json_dict()
    {'scenario_toml': '[sim]\\n', 'step': 12, 'robots': [0, 2], 'tree': 1}
    >>> w.found(0.25).replayed(value=0.2, step=13, tolerance=1e-6, chaotic=True).to_json_dict()
    ... # doctest: +NORMALIZE_WHITESPACE
    {'scenario_toml': '[sim]\\n', 'step': 12, 'robots': [0, 2], 'tree': 1, 'finder_step': 12,
     'finder_value': 0.25, 'replay_value': 0.2, 'replay_step': 13, 'replay_tolerance': 1e-06,
     'chaotic': True}
    >>> TrajectoryWitness("", -1, ())
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: step must be an int >= 0, got -1
    """

    scenario_toml: str
    step: int
    robots: tuple[int, ...]
    _: KW_ONLY
    extra: Mapping[str, Any] = field(default_factory=dict)
    finder_positions: list | None = None
    finder_step: int | None = None
    finder_value: float | None = None
    replay: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        _check(isinstance(self.scenario_toml, str), "scenario_toml must be a str",
               self.scenario_toml)
        _check(_is_int(self.step), "step must be an int >= 0", self.step)
        _check(all(_is_int(r) for r in self.robots), "robots must be ints >= 0", self.robots)
        object.__setattr__(self, "robots", tuple(self.robots))
        clash = set(self.extra) & {f.name for f in dataclasses.fields(self)}
        _check(not clash, "extra must not repeat a field", sorted(clash))
        _check(self.finder_step is None or _is_int(self.finder_step),
               "finder_step must be an int >= 0 or None", self.finder_step)

    def found(self, value: float | None) -> TrajectoryWitness:
        """This witness with the finder's measurement ``value`` at ``step``."""
        return dataclasses.replace(self, finder_step=self.step, finder_value=value)

    def replayed(self, *, value: float | None, step: int | None, tolerance: float,
                 chaotic: bool) -> TrajectoryWitness:
        """This witness with the independent replay's measurement."""
        return dataclasses.replace(self, replay={"replay_value": value, "replay_step": step,
                                                 "replay_tolerance": tolerance,
                                                 "chaotic": chaotic})

    def to_json_dict(self) -> dict[str, Any]:
        """The witness data: ``scenario_toml``, ``step``, ``robots``, the ``extra`` fields,
        then whichever of ``finder_positions``, ``finder_step``/``finder_value`` and the
        replay fields are known."""
        out = {"scenario_toml": self.scenario_toml, "step": self.step,
               "robots": list(self.robots), **self.extra}
        if self.finder_positions is not None:
            out["finder_positions"] = self.finder_positions
        if self.finder_step is not None:
            out |= {"finder_step": self.finder_step, "finder_value": self.finder_value}
        return out | dict(self.replay or {})


@dataclass(frozen=True)
class EpisodeBudget:
    """How much a simulation search ran: episodes, their seeds and their length.

    Parameters
    ----------
    episodes
        Episodes simulated.
    seeds
        Their seeds: single seeds, or a range written ``"first..last"``.
    steps_per_episode, startup_steps
        Main-loop and start-up steps of each episode.
    filter
        The safety filter in the loop (``"none"``, ``"cbf"``...).
    within_steps
        The deadline a claim checked against, when it has one.

    Examples
    --------
    >>> b = EpisodeBudget(5, (7, "100..103"), 400, 20, "none")
    >>> b.to_json_dict()
    {'episodes': 5, 'seeds': [7, '100..103'], 'steps_per_episode': 400, 'startup_steps': 20, \
'filter': 'none'}
    >>> b.deadline(90).to_json_dict()["within_steps"]
    90
    >>> EpisodeBudget(0, (), 400, 20, "none")
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: episodes must be an int >= 1, got 0
    """

    episodes: int
    seeds: tuple[int | str, ...]
    steps_per_episode: int
    startup_steps: int
    filter: str
    within_steps: int | None = None

    def __post_init__(self) -> None:
        _check(_is_int(self.episodes, 1), "episodes must be an int >= 1", self.episodes)
        object.__setattr__(self, "seeds", tuple(self.seeds))
        _check(bool(self.seeds) and all(_is_int(s) or isinstance(s, str) for s in self.seeds),
               "seeds must be a non-empty sequence of ints or ranges", self.seeds)
        for name in ("steps_per_episode", "startup_steps"):
            _check(_is_int(getattr(self, name)), f"{name} must be an int >= 0",
                   getattr(self, name))
        _check(self.within_steps is None or _is_int(self.within_steps),
               "within_steps must be an int >= 0 or None", self.within_steps)

    def deadline(self, steps: int) -> EpisodeBudget:
        """This budget, checked against a deadline of ``steps`` steps."""
        return dataclasses.replace(self, within_steps=steps)

    def to_json_dict(self) -> dict[str, Any]:
        """``episodes``, ``seeds``, ``steps_per_episode``, ``startup_steps``, ``filter`` and,
        when set, ``within_steps``."""
        out = {"episodes": self.episodes, "seeds": list(self.seeds),
               "steps_per_episode": self.steps_per_episode, "startup_steps": self.startup_steps,
               "filter": self.filter}
        if self.within_steps is not None:
            out["within_steps"] = self.within_steps
        return out


_PAYLOADS = (CertifiedPoint, TrajectoryWitness, EpisodeBudget)


def plain(value: Any) -> Any:
    """``value`` with every payload in it (in mappings, lists and tuples) replaced by its
    ``to_json_dict()``; anything without a payload is returned as it is.

    Examples
    --------
    >>> plain({"search_budget": EpisodeBudget(1, (7,), 10, 0, "cbf"), "n": 3})
    {'search_budget': {'episodes': 1, 'seeds': [7], 'steps_per_episode': 10, \
'startup_steps': 0, 'filter': 'cbf'}, 'n': 3}
    >>> x = {"a": [1, 2]}
    >>> plain(x) is x
    True
    """
    if isinstance(value, _PAYLOADS):
        return value.to_json_dict()
    if isinstance(value, Mapping):
        items = {k: plain(v) for k, v in value.items()}
        return value if all(items[k] is v for k, v in value.items()) else items
    if isinstance(value, list | tuple):
        items = [plain(v) for v in value]
        if all(a is b for a, b in zip(items, value, strict=True)):
            return value
        return items if isinstance(value, list) else tuple(items)
    return value
