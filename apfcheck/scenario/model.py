"""Frozen dataclasses describing one scenario: arena, potential, bodies, robots, energy, sim.

This module owns the *shape* of a scenario and the declaration of every key. Parsing and
validation live in :mod:`apfcheck.scenario.io`; the dataclasses here only hold already-validated
values, so every other module may trust them.  Field names are the TOML keys of
docs/scenario.md and are the same everywhere in apfcheck (``k_att``, ``k_rep``, ``rho0``,
``max_speed``, ``dt``, ``seed``).  Each key is declared once, on its field (:func:`key`): type,
unit, range, default, converter, meaning and provenance (:class:`Key`); the parser, the docs
tables, the annotated output and the tracing table are generated from these declarations
(:mod:`apfcheck.scenario.schema`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import MISSING, dataclass, field
from typing import Any

import numpy as np

from apfcheck.scenario import convert as cv
from apfcheck.scenario import limits

__all__ = [
    "ALLOCATIONS",
    "ATTRACTIVE_FAMILIES",
    "CBF_VARIANTS",
    "DISTANCE_MODES",
    "DYNAMICS",
    "ENGINES",
    "FILTERS",
    "FIRE_BURN_RULES",
    "IDLE_RULES",
    "LAYOUT",
    "LYAPUNOV_DYNAMICS",
    "RECHARGE_ORDERS",
    "REPULSIVE_FAMILIES",
    "SECTIONS",
    "ZONE_TESTS",
    "Arena",
    "Assumption",
    "Cbf",
    "Checks",
    "Dock",
    "Energy",
    "Fire",
    "FireRules",
    "Fixed",
    "Key",
    "Lyapunov",
    "Potential",
    "Reading",
    "Robots",
    "Scenario",
    "Sim",
    "Table",
    "Tree",
    "Variant",
    "key",
    "scenario_keys",
]

DISTANCE_MODES = ("center", "surface")
DYNAMICS = ("single_integrator", "unicycle")
ALLOCATIONS = ("nearest-energy", "nearest", "fixed-order")
FILTERS = ("none", "robotarium", "cbf")
#: Who integrates the motion: apfcheck's compiled kernels, or the Robotarium simulator
#: (package ``rps``, the optional ``[robotarium]`` extra).
ENGINES = ("apfcheck", "robotarium")
ATTRACTIVE_FAMILIES = ("quadratic", "conic", "quadratic-conic")
REPULSIVE_FAMILIES = ("khatib", "ge-cui", "exponential", "navigation-function", "expression")
LYAPUNOV_DYNAMICS = ("single-integrator", "unicycle")
IDLE_RULES = ("stop", "avoid")
#: Which burning fires lose intensity in a step: every fire with a robot in its radius, or only
#: the current one (the first still burning, in list order), as the published script does.
FIRE_BURN_RULES = ("every", "current")
#: Which control points a step's fire-zone and dock tests use: those it moved the robots to, or
#: those it started from (the published script tests the points it read before ``r.step()``).
ZONE_TESTS = ("post-step", "pre-step")
#: When in a step a low robot at the dock is recharged: before the fires' update (so the
#: extinguish freeze already sees it recharged) or after it (the published script).
RECHARGE_ORDERS = ("before-fires", "after-fires")
#: How the linear CBF QP of §2.6 is posed (``apfcheck.cbf.safety_filter``'s ``variant``).
CBF_VARIANTS = ("centralised", "decentralised", "per-robot")


@dataclass(frozen=True)
class Key:
    """What one scenario key is, declared once on the dataclass field that holds it.

    Everything that describes a key is generated from this declaration: the parser's converter,
    the rows of docs/scenario.md, the comments of ``apfcheck scenario show --annotated``.
    ``type``, ``unit``, ``range`` and ``meaning`` are the cells of the key's row in
    docs/scenario.md (markdown, one line each).  ``convert`` is the converter the parser applies
    (:mod:`apfcheck.scenario.convert`), ``None`` where a builder of its own reads the key (the
    potential families, Lyapunov candidates, readings).  ``default_text`` is the default cell
    where the field's default is not a TOML literal (``None`` values: ``"sampled"``,
    ``"none"``); otherwise it is generated from the default.

    ``provenance`` says what fixes the key's value in the ``paper`` preset (the paper's text as
    written): a section of the paper (``"§1.5"``, ``"§2.1.1 eq. (2)"``) where the text fixes it,
    ``"assumption <id>"`` where apfcheck chose it (the assumption that declares the choice),
    ``"file"`` for keys that describe the file or the checks it asks for rather than the
    modelled system, ``"unsourced"`` where nothing is known.  A unit test holds it to the
    preset's own census.
    """

    type: str
    unit: str
    range: str
    meaning: str
    provenance: str
    convert: Callable[[Any, str], Any] | None = None
    default_text: str | None = None

    @property
    def source(self) -> str | None:
        """The paper's section where the text fixes the value, else None.

        Examples
        --------
        >>> Key("number", "1/time", "> 0", "Attractive gain.", "§1.5").source
        '§1.5'
        """
        return self.provenance if self.provenance.startswith("§") else None

    @property
    def assumption(self) -> str | None:
        """The id of the assumption under which apfcheck chose the value, else None.

        Examples
        --------
        >>> Key("number", "length", "> 0", "Body radius.", "assumption robot-radius").assumption
        'robot-radius'
        """
        kind, _, ident = self.provenance.partition(" ")
        return ident if kind == "assumption" else None


def key(default: Any = MISSING, /, *, type: str, unit: str, range: str, meaning: str,
        provenance: str, convert: Callable[[Any, str], Any] | None = None,
        default_text: str | None = None) -> Any:
    """A dataclass field holding ``default`` (none given: required) and its :class:`Key`."""
    return field(default=default, metadata={"key": Key(type, unit, range, meaning, provenance,
                                                       convert, default_text)})


@dataclass(frozen=True)
class Reading:
    """One way to read an assumption: the scenario keys it sets.

    ``overrides`` holds ``(dotted_key, value)`` pairs, e.g. ``(("sim.idle", "avoid"),)``; a
    value is a TOML value with arrays as tuples and tables as :class:`Table`.  Applying a
    reading (:func:`apfcheck.scenario.apply_reading`) sets those keys and re-validates.
    """

    name: str
    overrides: tuple[tuple[str, object], ...]
    cites: str = ""
    """The source text this reading interprets (section and quote); empty if not given."""

    def as_dict(self) -> dict[str, object]:
        """The overrides as ``{dotted_key: plain TOML value}`` (lists and dicts).

        Examples
        --------
        >>> Reading("avoid", (("sim.idle", "avoid"),)).as_dict()
        {'sim.idle': 'avoid'}
        """
        return {k: thaw(v) for k, v in self.overrides}


@dataclass(frozen=True)
class Assumption:
    """A modelling choice a scenario makes, with a stable ``id``.

    ``readings`` lists the ways the source can be read where it leaves the choice open (empty
    when it does not); the reading whose keys equal the scenario's values is the one in force.
    """

    id: str = key(type="string", unit="-", range="`[a-z0-9][a-z0-9._-]*`, unique in the file",
        convert=cv.ident, provenance="file",
        meaning="Stable id of the assumption; robustness records name it.")
    text: str = key(type="string", unit="-", range="non-empty", convert=cv.nonempty_text,
        provenance="file",
        meaning="The assumption in words.")
    readings: tuple[Reading, ...] = key((), type="array of `{ name, cites, set }` tables",
        unit="-", range="at most 64 (256 in the file); names unique in the assumption",
        convert=None, provenance="file",
        meaning=("The ways the source can be read where it leaves the choice open; `cites` is the"
                 " text the reading interprets, `set` a non-empty table of scenario keys the "
                 "reading gives."))
    keys: tuple[str, ...] = key((), type="array of strings", unit="-",
        range="scenario keys (`section.key`, `trees`, `fires`), none fixed by `[[fixed]]`",
        convert=None, provenance="file",
        meaning="Keys the assumption declares without varying them.")
    """Scenario keys the assumption fixes besides those its readings set (census keys:
    ``"sim.engine"``, ``"fires"``); a choice the file declares but does not vary."""

    @property
    def covers(self) -> tuple[str, ...]:
        """Every scenario key the assumption declares: ``keys`` and the keys its readings set.

        Examples
        --------
        >>> a = Assumption("idle", "t", (Reading("avoid", (("sim.idle", "avoid"),)),),
        ...                keys=("sim.engine",))
        >>> a.covers
        ('sim.engine', 'sim.idle')
        """
        return tuple(sorted({*self.keys, *(k for r in self.readings for k, _ in r.overrides)}))


@dataclass(frozen=True)
class Fixed:
    """Scenario keys the source text fixes explicitly, with the quote that fixes them.

    ``set`` holds ``(dotted_key, value)`` pairs as the text gives them (the form of a
    :class:`Reading`'s ``overrides``); ``source`` is where (``"§1.5"``), ``quote`` the words.
    A key fixed by the text gets no reading: where the text is explicit there is nothing to
    read another way.
    """

    source: str = key(type="string", unit="-", range="non-empty", convert=cv.nonempty_text,
        provenance="file",
        meaning="Where the text fixes the keys (`\"§1.5\"`).")
    quote: str = key(type="string", unit="-", range="non-empty", convert=cv.nonempty_text,
        provenance="file",
        meaning="The words that fix them.")
    # the TOML key; ``overrides`` as for a reading
    set: tuple[tuple[str, object], ...] = key(type="table of scenario keys", unit="-",
        range="non-empty; valid on its own; no reading may set these keys", convert=None,
        provenance="file",
        meaning="The keys and the values the text gives.")

    @property
    def overrides(self) -> tuple[tuple[str, object], ...]:
        """The fixed ``(dotted_key, value)`` pairs (the TOML ``set`` table)."""
        return self.set

    def as_dict(self) -> dict[str, object]:
        """The fixed keys as ``{dotted_key: plain TOML value}``.

        Examples
        --------
        >>> Fixed("§1.5", "Number of robots (N): 5", (("robots.count", 5),)).as_dict()
        {'robots.count': 5}
        """
        return {k: thaw(v) for k, v in self.overrides}


@dataclass(frozen=True)
class Variant:
    """A labelled design variant: a departure from the source on purpose, not a reading of it.

    Variants are never run by the sensitivity pass, so they cannot make a result
    reading-dependent; ``apfcheck scenario show --variant NAME`` writes the varied file.
    """

    name: str = key(type="string", unit="-", range="`[a-z0-9][a-z0-9._-]*`, unique in the file",
        convert=cv.ident, provenance="file",
        meaning="Name of the design variant (`--variant NAME`).")
    text: str = key(type="string", unit="-", range="non-empty", convert=cv.nonempty_text,
        provenance="file",
        meaning="What the variant changes and why it is a departure, not a reading.")
    # the TOML key; ``overrides`` as for a reading
    set: tuple[tuple[str, object], ...] = key(type="table of scenario keys", unit="-",
        range="non-empty, valid on this file", convert=None, provenance="file",
        meaning="The keys the variant sets.")

    @property
    def overrides(self) -> tuple[tuple[str, object], ...]:
        """The ``(dotted_key, value)`` pairs the variant sets (the TOML ``set`` table)."""
        return self.set


class Table(tuple):
    """A TOML table inside a reading's value, frozen as sorted ``(key, value)`` pairs so that
    scenarios stay hashable."""

    __slots__ = ()


def thaw(value: object) -> object:
    """A frozen reading value back as plain TOML data: tuples to lists, tables to dicts."""
    if isinstance(value, Table):
        return {k: thaw(v) for k, v in value}
    if isinstance(value, tuple):
        return [thaw(v) for v in value]
    return value


@dataclass(frozen=True)
class Arena:
    """Rectangular workspace ``bounds = (xmin, xmax, ymin, ymax)``."""

    bounds: tuple[float, float, float, float] = key((-1.0, 1.0, -1.0, 1.0),
        type="array of 4 numbers", unit="length", range="xmin < xmax, ymin < ymax",
        convert=cv.bounds, provenance="§1.4",
        meaning=("`[xmin, xmax, ymin, ymax]`: the workspace. Trees, fires, the dock and every "
                 "robot body must start inside it."))

    def contains(self, point: tuple[float, float], *, margin: float = 0.0) -> bool:
        """Whether ``point`` lies in the arena shrunk by ``margin`` on every side."""
        xmin, xmax, ymin, ymax = self.bounds
        x, y = point
        return xmin + margin <= x <= xmax - margin and ymin + margin <= y <= ymax - margin


@dataclass(frozen=True)
class Potential:
    """Parameters of the artificial potential field (paper §1.6, eq. 1-2).

    ``distance="center"`` takes rho to the centre of a repeller (eq. 2 literally);
    ``distance="surface"`` takes rho as the gap between the robot's body and the repeller's
    body (``||q - c|| - r_body - r_robot``), so the pole sits at contact. Fires have no body and
    always use the centre.
    """

    k_att: float = key(1.0, type="number", unit="1/time", range="> 0", convert=cv.positive,
        provenance="§1.5",
        meaning="Attractive gain.")
    k_rep: float = key(0.3, type="number", unit="length^4/time", range=">= 0",
        convert=cv.nonnegative, provenance="§1.5",
        meaning="Repulsive gain (0 switches repulsion off).")
    rho0: float = key(0.2, type="number", unit="length", range="> 0", convert=cv.positive,
        provenance="assumption rho0",
        meaning="Influence radius of trees and robots.")
    distance: str = key("center", type="string", unit="-", range="one of the allowed values",
        convert=cv.choice(DISTANCE_MODES), provenance="§2.1.1 eq. (2)",
        meaning=("`\"center\"`: rho is the distance to the repeller's centre (the paper's eq. 2 "
                 "literally). `\"surface\"`: rho is the gap between the two bodies, `||q - c|| - "
                 "r_body - r_robot`, so the pole sits at contact (a design variant of the `paper`"
                 " preset, not a reading of it). Fires have no body and always use the centre."))
    robots_repel: bool = key(True, type="boolean", unit="-", range="-", convert=cv.boolean,
        provenance="§1.3",
        meaning="Other robots repel (with `rho0`).")
    fires_repel: bool = key(False, type="boolean", unit="-", range="-", convert=cv.boolean,
        provenance="assumption fires-repel",
        meaning="Fires repel too, including the fire a robot is sent to.")
    fire_rho0: tuple[float, ...] = key((0.2,), type="array of numbers", unit="length",
        range="at least 1 entry, each > 0", convert=cv.array(cv.positive, min_length=1),
        provenance="assumption fires-repel",
        meaning=("With `fires_repel`, every fire repels once per listed radius (`paper-code`: "
                 "`[0.2, 0.21]`)."))
    # Potential families (docs/scenario.md; formulas in apfcheck.potential.families). The
    # defaults are the paper's eq. (18) and eq. (2); a family's own parameters are None
    # unless that family is chosen.
    attractive: str = key("quadratic", type="string", unit="-", range="one of the allowed values",
        convert=None, provenance="§2.2.2 eq. (18), §2.1.1 eq. (2)",
        meaning=("The attraction, with d the distance to the goal. `\"quadratic\"`: k_att/2 d^2 "
                 "(the paper's eq. 18). `\"conic\"`: k_att d, a constant pull, not differentiable"
                 " at the goal. `\"quadratic-conic\"`: k_att/2 d^2 up to "
                 "`potential.switch_distance` d*, then d* k_att d - k_att/2 d*^2 (once "
                 "differentiable)."))
    switch_distance: float | None = key(None, type="number", unit="length",
        range="> 0; only with `attractive = \"quadratic-conic\"` (and then required)",
        convert=None, provenance="§2.2.2 eq. (18), §2.1.1 eq. (2)", default_text="none",
        meaning="d*, where the quadratic attraction turns conic.")
    repulsive: str = key("khatib", type="string", unit="-", range="one of the allowed values",
        convert=None, provenance="§2.2.2 eq. (18), §2.1.1 eq. (2)",
        meaning=("The repulsion, one term per repeller. `\"khatib\"`: k_rep/2 (1/rho - 1/rho0)^2 "
                 "inside rho0 (the paper's eq. 2). `\"ge-cui\"`: the same times d^n, so it "
                 "vanishes at the goal. `\"exponential\"`: gain exp(-rho/length), no pole and no "
                 "cut-off (rho0 unused). `\"navigation-function\"`: Rimon-Koditschek's navigation"
                 " function for the sphere world of the trees, replacing attraction and "
                 "repulsion (k_att, k_rep, rho0, fire and robot repellers unused). "
                 "`\"expression\"`: your own formula, `potential.expression`."))
    n: float | None = key(None, type="number", unit="-",
        range="in (0, 64]; only with `repulsive = \"ge-cui\"`", convert=None,
        provenance="§2.2.2 eq. (18), §2.1.1 eq. (2)", default_text="none",
        meaning="Exponent n of the goal distance in the Ge-Cui term.")
    gain: float | None = key(None, type="number", unit="-",
        range="> 0; only with `repulsive = \"exponential\"` (and then required)", convert=None,
        provenance="§2.2.2 eq. (18), §2.1.1 eq. (2)", default_text="none",
        meaning="Height of the exponential barrier.")
    length: float | None = key(None, type="number", unit="length",
        range="> 0; only with `repulsive = \"exponential\"` (and then required)", convert=None,
        provenance="§2.2.2 eq. (18), §2.1.1 eq. (2)", default_text="none",
        meaning="Decay length of the exponential barrier.")
    kappa: float | None = key(None, type="number", unit="-",
        range=("an integer in [1, 1000]; only with `repulsive = \"navigation-function\"` (and "
               "then required)"),
        convert=None, provenance="§2.2.2 eq. (18), §2.1.1 eq. (2)", default_text="none",
        meaning=("The navigation function's exponent kappa; large enough, U has one minimum (the "
                 "goal) and one saddle per obstacle."))
    expression: str | None = key(None, type="string", unit="-",
        range=("the restricted expression grammar (README, [Safe "
               "expressions](../README.md#safe-expressions)), in `rho`, `rho0`, `k_rep`, "
               "`d_goal`; real and finite for every `rho` in (0, D] and `d_goal` in [0, D], D the"
               " arena's diagonal (sampled at load); only with `repulsive = \"expression\"` (and "
               "then required)"),
        convert=None, provenance="§2.2.2 eq. (18), §2.1.1 eq. (2)", default_text="none",
        meaning=("One repeller's potential, taken exactly as written (use `piecewise` for a "
                 "cut-off; `min`, `max` and `abs` are differentiated as the `piecewise` they "
                 "stand for). Never passed to `eval`."))


@dataclass(frozen=True)
class Lyapunov:
    """A Lyapunov candidate to check along the closed loop (claim ``lyapunov.decrease``).

    ``expression`` is in the state variables (``x, y`` and, for the unicycle, ``theta``),
    the goal ``gx, gy`` and the potential ``U``. ``region`` is a box ``(xmin, xmax, ymin,
    ymax)``; ``None`` means the arena. ``goal`` is the point the robot is driven to; ``None``
    means the dock.
    """

    id: str = key(type="string", unit="-", range="1-64 letters, digits, `-`, `_` or `.`; unique",
        convert=None, provenance="file",
        meaning="Name of the candidate in the report.")
    expression: str = key(type="string", unit="-",
        range=("the restricted expression grammar (README, [Safe "
               "expressions](../README.md#safe-expressions)), in `x`, `y` (and `theta` for the "
               "unicycle), `gx`, `gy` and `U`; real and finite on the free part of `region` and "
               "at `goal` (sampled at load; a complex candidate is refused, not left "
               "inconclusive)"),
        convert=None, provenance="file",
        meaning="The candidate V, e.g. `\"(x - gx)^2 + (y - gy)^2\"`.")
    dynamics: str = key("single-integrator", type="string", unit="-",
        range="one of the allowed values", convert=None, provenance="file",
        meaning=("Along which closed loop V is checked. `\"single-integrator\"`: q' = -grad U. "
                 "`\"unicycle\"`: the unicycle with its projection point."))
    region: tuple[float, float, float, float] | None = key(None, type="array of 4 numbers",
        unit="length", range="xmin < xmax, ymin < ymax", convert=None, provenance="file",
        default_text="none",
        meaning="`[xmin, xmax, ymin, ymax]` where V must decrease; when absent, the arena.")
    goal: tuple[float, float] | None = key(None, type="array of 2 numbers", unit="length",
        range="finite", convert=None, provenance="file", default_text="none",
        meaning="The point the robot is driven to; when absent, the dock.")


@dataclass(frozen=True)
class Tree:
    """An unburnt tree: a static circular obstacle."""

    center: tuple[float, float] = key(type="array of 2 numbers", unit="length",
        range="inside `arena.bounds`", convert=cv.point, provenance="assumption tree-layout",
        meaning="`[x, y]` of the trunk.")
    radius: float = key(0.05, type="number", unit="length", range="> 0", convert=cv.positive,
        provenance="assumption tree-layout",
        meaning=("Body radius (used by `distance = \"surface\"`, the CBF filter and the "
                 "tree-collision monitor)."))


@dataclass(frozen=True)
class Fire:
    """A burning tree. ``radius`` is the extinguishing range, not a body."""

    center: tuple[float, float] = key(type="array of 2 numbers", unit="length",
        range="inside `arena.bounds`", convert=cv.point, provenance="assumption fire-positions",
        meaning="`[x, y]` of the fire.")
    radius: float = key(0.21, type="number", unit="length", range="> 0", convert=cv.positive,
        provenance="assumption fire-positions",
        meaning="Extinguishing range: a robot within it reduces the fire. Not a body.")
    intensity: float = key(1.0, type="number", unit="-", range="> 0", convert=cv.positive,
        provenance="assumption fire-positions",
        meaning="Starting intensity.")


@dataclass(frozen=True)
class Dock:
    """The charging dock; a low robot within ``radius`` of ``center`` recharges."""

    center: tuple[float, float] = key((0.9, -0.9), type="array of 2 numbers", unit="length",
        range="inside `arena.bounds`", convert=cv.point, provenance="§1.5",
        meaning="The charging dock.")
    radius: float = key(0.1, type="number", unit="length", range="> 0", convert=cv.positive,
        provenance="§1.5",
        meaning="A low robot whose control point comes within this distance is recharged.")


@dataclass(frozen=True)
class Robots:
    """The team. ``positions`` is ``None`` when starts are sampled from ``Sim.seed``.

    ``max_speed`` is per unit time, so one step moves at most ``max_speed * dt``.
    The wheel and angular limits only apply to ``dynamics="unicycle"``.
    """

    count: int = key(5, type="integer", unit="-", range=f"1 to {limits.MAX_ROBOTS}",
        convert=cv.integer(lo=1, hi=limits.MAX_ROBOTS, limit="MAX_ROBOTS"), provenance="§1.5",
        meaning="Team size. When it differs from 5, `robots.battery` is required.")
    battery: tuple[float, ...] = key((95.0, 90.0, 95.0, 55.0, 85.0), type="array of numbers",
        unit="percent", range="one entry per robot, each > 0 and <= `energy.recharge_to`",
        convert=cv.array(cv.positive), provenance="§1.5",
        meaning="Starting battery levels.")
    positions: tuple[tuple[float, float], ...] | None = key(None, type="array of `[x, y]`",
        unit="length",
        range=("one entry per robot; each body inside the box covering `arena.bounds` and "
               "`checks.bounds`, not overlapping a tree body or another robot"),
        convert=cv.array(cv.point), provenance="assumption starts", default_text="sampled",
        meaning=("Explicit start positions of the robot centres. When absent, starts are drawn "
                 "from `sim.seed` (uniform over the arena shrunk by the robot radius, rejecting "
                 "overlaps), so the same file always gives the same starts."))
    headings: tuple[float, ...] | None = key(None, type="array of numbers", unit="rad",
        range="one entry per robot", convert=cv.array(cv.real),
        provenance="assumption dynamics-dt", default_text="sampled",
        meaning="Unicycle only: initial headings. When absent they are drawn from `sim.seed`.")
    """Initial headings in radians (unicycles); ``None`` draws them from ``Sim.seed``."""
    radius: float = key(0.055, type="number", unit="length", range="> 0", convert=cv.positive,
        provenance="assumption robot-radius",
        meaning="Body radius (the Robotarium's 0.11 diameter).")
    max_speed: float = key(0.1, type="number", unit="length/time", range="> 0",
        convert=cv.positive, provenance="§1.5",
        meaning=("The APF velocity is scaled down to this norm when larger; one step moves at "
                 "most `max_speed * dt`."))
    dynamics: str = key("single_integrator", type="string", unit="-",
        range="one of the allowed values", convert=cv.choice(DYNAMICS),
        provenance="assumption dynamics-dt",
        meaning=("`\"single_integrator\"`: the robot centre moves with the commanded velocity. "
                 "`\"unicycle\"`: a differential-drive robot; the velocity commands a point "
                 "`projection_distance` ahead of the axle and is mapped to forward and angular "
                 "speed. Headings start from `sim.seed`."))
    projection_distance: float = key(0.05, type="number", unit="length", range="> 0",
        convert=cv.positive, provenance="assumption dynamics-dt",
        meaning="Unicycle only: how far ahead of the axle the controlled point is.")
    max_angular_speed: float = key(float(np.pi), type="number", unit="rad/time", range="> 0",
        convert=cv.positive, provenance="assumption dynamics-dt",
        meaning="Unicycle only: \\|w\\| is clipped to this.")
    max_wheel_speed: float = key(12.5, type="number", unit="rad/time", range="> 0",
        convert=cv.positive, provenance="assumption dynamics-dt",
        meaning="Unicycle only: wheel speeds above it are capped (and recorded as an event).")
    wheel_radius: float = key(0.016, type="number", unit="length", range="> 0",
        convert=cv.positive, provenance="assumption dynamics-dt",
        meaning="Unicycle only: wheel radius for the wheel-speed cap.")
    base_length: float = key(0.105, type="number", unit="length", range="> 0",
        convert=cv.positive, provenance="assumption dynamics-dt",
        meaning="Unicycle only: distance between the wheels.")
    wheel_round_trip: bool = key(True, type="boolean", unit="-", range="-", convert=cv.boolean,
        provenance="assumption dynamics-dt",
        meaning=("Unicycle only. `true`: every step converts (v, w) to wheel speeds, caps them at"
                 " `max_wheel_speed` and converts back before integrating (the Robotarium the "
                 "published script was written for does this in its `step`). `false`: (v, w) are "
                 "integrated as commanded, and a wheel over the cap is only recorded as an event "
                 "(the PyPI package `robotarium-python-simulator` 0.0.0 never converts). The two "
                 "differ by rounding alone when no wheel reaches the cap."))
    """Unicycles: every step converts (v, w) to wheel speeds, caps them at
    ``max_wheel_speed`` and converts back; ``False`` integrates (v, w) as commanded."""


@dataclass(frozen=True)
class Energy:
    """Battery model: eq. 26's flat decay plus the optional costs of §1.2 (zero by default).

    ``reference`` is E_ref of eq. (28); ``None`` takes ``low_threshold``, the level a robot is
    meant to return at.  ``distance_cost`` is charged per unit of distance travelled,
    ``obstacle_cost`` per step spent within ``Potential.rho0`` of a tree, ``extinguish_cost`` per
    step spent extinguishing.  ``recharge_order`` places the dock's recharge before the fires'
    update of a step (``"before-fires"``) or after it (``"after-fires"``, the published script).
    """

    decay_per_step: float = key(0.025, type="number", unit="percent/step", range=">= 0",
        convert=cv.nonnegative, provenance="assumption dynamics-dt",
        meaning="Flat battery loss every step (the paper's eq. 26).")
    low_threshold: float = key(25.0, type="number", unit="percent",
        range=">= 0 and < `energy.recharge_to`", convert=cv.nonnegative, provenance="§1.5",
        meaning="Below it a robot is low: it stops fighting fires and heads for the dock.")
    recharge_to: float = key(100.0, type="number", unit="percent", range="> 0",
        convert=cv.positive, provenance="§1.7",
        meaning="Level a robot is set to once it reaches the dock while low.")
    reference: float | None = key(None, type="number", unit="percent", range=">= 0",
        convert=cv.nonnegative, provenance="assumption e-ref",
        default_text="unset (= `energy.low_threshold`)",
        meaning=("E_ref of eq. (28), the level the energy Lyapunov argument says E tends to; the "
                 "paper gives none. Read by `energy.lyapunov`."))
    distance_cost: float = key(0.0, type="number", unit="percent/length", range=">= 0",
        convert=cv.nonnegative, provenance="assumption energy-costs",
        meaning="Extra loss per unit of distance travelled.")
    obstacle_cost: float = key(0.0, type="number", unit="percent/step", range=">= 0",
        convert=cv.nonnegative, provenance="assumption energy-costs",
        meaning="Extra loss per step spent within `potential.rho0` of a tree.")
    extinguish_cost: float = key(0.0, type="number", unit="percent/step", range=">= 0",
        convert=cv.nonnegative, provenance="assumption energy-costs",
        meaning="Extra loss per step spent extinguishing.")
    recharge_order: str = key("before-fires", type="string", unit="-",
        range="one of the allowed values", convert=cv.choice(RECHARGE_ORDERS),
        provenance="assumption implementation",
        meaning=("When in a step a low robot at the dock is recharged. `\"before-fires\"`: right "
                 "after its battery decays, before the fires' update, so a robot recharged in "
                 "this step no longer pauses extinguishing (`fire.pause_when_any_low`). "
                 "`\"after-fires\"`: after the fires' update, so the freeze of this step still "
                 "sees the robot low (the published script: it checks that every battery is >= "
                 "25 before it recharges)."))


@dataclass(frozen=True)
class FireRules:
    """How fires burn down. ``pause_when_any_low`` is the published script's freeze:
    no fire shrinks while any robot is below the low-battery threshold.  ``burn = "every"``
    lowers every burning fire with a robot in its radius; ``"current"`` only the first fire
    still burning, in list order (the published script's ``fires[fire_index]``)."""

    reduction_rate: float = key(0.001, type="number", unit="intensity/step/robot", range="> 0",
        convert=cv.positive, provenance="assumption dynamics-dt",
        meaning="A fire loses this much per step for every robot within its radius.")
    threshold: float = key(0.01, type="number", unit="intensity", range=">= 0",
        convert=cv.nonnegative, provenance="§1.5",
        meaning="A fire is out once its intensity is at or below this.")
    pause_when_any_low: bool = key(False, type="boolean", unit="-", range="-", convert=cv.boolean,
        provenance="§1.4",
        meaning="The published script's freeze: no fire shrinks while any robot is low.")
    burn: str = key("every", type="string", unit="-", range="one of the allowed values",
        convert=cv.choice(FIRE_BURN_RULES), provenance="§1.4",
        meaning=("Which fires burn down in a step. `\"every\"`: every burning fire loses "
                 "`reduction_rate` for each robot within its radius (the paper's text). "
                 "`\"current\"`: only the current fire, the first still burning in list order "
                 "(the fire `allocation = \"fixed-order\"` sends the robots to), loses it; robots"
                 " inside another fire's radius do nothing to it (the published script's "
                 "`fires[fire_index]`)."))


@dataclass(frozen=True)
class Sim:
    """Run control: horizon, step, seed, allocation rule, safety filter and idle rule.

    ``idle = "stop"`` gives an idle robot (no fire to fight) ``u = 0``; ``"avoid"`` keeps the
    repulsive part of its APF force (no attraction).  A depleted robot always holds still.
    ``zone_test`` says which control points a step's fire-zone and dock tests use: those after
    the step's motion (``"post-step"``) or those it started from (``"pre-step"``, the
    published script).
    """

    steps: int = key(3000, type="integer", unit="steps", range=f"1 to {limits.MAX_STEPS}",
        convert=cv.integer(lo=1, hi=limits.MAX_STEPS, limit="MAX_STEPS"),
        provenance="assumption dynamics-dt",
        meaning="Main-loop steps (after the start-up phase).")
    dt: float = key(1.0, type="number", unit="time", range="> 0", convert=cv.positive,
        provenance="assumption dynamics-dt",
        meaning="Euler step length.")
    seed: int = key(42, type="integer", unit="-", range="0 to 4294967295",
        convert=cv.integer(lo=0, hi=2**32 - 1), provenance="assumption starts",
        meaning="Seeds sampled starts, unicycle headings and start-up targets.")
    allocation: str = key("nearest-energy", type="string", unit="-",
        range="one of the allowed values", convert=cv.choice(ALLOCATIONS),
        provenance="assumption allocation",
        meaning=("Which fire each robot fights. `\"nearest-energy\"`: a minimum-cost assignment "
                 "of available robots to burning fires, cost = distance x `recharge_to` / "
                 "battery, the team split evenly over the burning fires, recomputed only when "
                 "the set of available robots or burning fires changes. `\"nearest\"`: every "
                 "available robot targets its nearest burning fire, no cap per fire (ties to "
                 "the lower fire index), recomputed on the same changes. `\"fixed-order\"`: every"
                 " robot that is not low targets the first fire still burning (the published "
                 "script)."))
    filter: str = key("none", type="string", unit="-", range="one of the allowed values",
        convert=cv.choice(FILTERS), provenance="assumption filter",
        meaning=("Safety filter between the APF velocity and the robots. `\"none\"`: none. "
                 "`\"cbf\"`: the paper's §2.6 control barrier function QP (robot pairs with d_min"
                 " = 2 x `robots.radius`, tree bodies, the speed bound). `\"robotarium\"`: the "
                 "Robotarium single-integrator barrier certificate (gamma h^3 with gamma = 100 "
                 "and safety radius 0.17, between control points). A failed or inaccurate solve"
                 " stops the robots for that step and is recorded as an event."))
    startup_steps: int = key(0, type="integer", unit="steps", range=f"0 to {limits.MAX_STEPS}",
        convert=cv.integer(lo=0, hi=limits.MAX_STEPS, limit="MAX_STEPS"),
        provenance="assumption starts",
        meaning=("Steps before the main loop that drive the robots to random targets in the arena"
                 " (drawn from `sim.seed`), with no potential field."))
    stop_when_fires_out: bool = key(False, type="boolean", unit="-", range="-",
        convert=cv.boolean, provenance="assumption run-length",
        meaning="End the run as soon as every fire is out.")
    startup_targets: tuple[tuple[float, float], ...] | None = key(None, type="array of `[x, y]`",
        unit="length", range="one entry per robot", convert=cv.array(cv.point),
        provenance="assumption starts", default_text="sampled",
        meaning=("Goals of the start-up phase (`sim.startup_steps`), one per robot. When absent "
                 "they are drawn from `sim.seed`."))
    """Start-up phase goals, one per robot; ``None`` draws them from ``seed``."""
    engine: str = key("apfcheck", type="string", unit="-", range="one of the allowed values",
        convert=cv.choice(ENGINES), provenance="assumption implementation",
        meaning=("Who moves the robots. `\"apfcheck\"`: apfcheck's own compiled simulator. "
                 "`\"robotarium\"`: the Robotarium simulator itself (package `rps`, optional "
                 "extra `pip install -e '.[robotarium]'`), with its own barrier certificate and"
                 " its own collision, boundary and actuator checks."))
    idle: str = key("stop", type="string", unit="-", range="one of the allowed values",
        convert=cv.choice(IDLE_RULES), provenance="assumption idle-rule",
        meaning=("What a robot with no burning fire to fight (idle) does. `\"stop\"`: it holds "
                 "still (`u = 0`) and reacts to nothing. `\"avoid\"`: it keeps the repulsive part"
                 " of its APF force (no attraction, same speed cap), so it still moves out of "
                 "other robots' and trees' way. A depleted robot (battery <= 0) always holds "
                 "still."))
    zone_test: str = key("post-step", type="string", unit="-", range="one of the allowed values",
        convert=cv.choice(ZONE_TESTS), provenance="assumption implementation",
        meaning=("Which control points a step's fire-zone test (`fires[].radius`) and dock test "
                 "(`dock.radius`) use. `\"post-step\"`: the points the step moved the robots to. "
                 "`\"pre-step\"`: the points the step started from, before the motion (the "
                 "published script tests the points it read before `r.step()`)."))


@dataclass(frozen=True)
class Cbf:
    """Gains of the linear CBF form ``grad h^T u + alpha h >= 0`` (paper §2.6 gives none).

    ``alpha`` is per unit time; ``d_min`` is the robot-robot safety distance, ``None`` for two
    robot radii.  ``variant`` poses the QP: ``"centralised"`` (one joint QP over all robots),
    ``"decentralised"`` (one QP per robot, half of every pair's ``alpha h`` each) or
    ``"per-robot"`` (§2.6 literally: one QP per robot, the full ``alpha h`` each).  The
    Robotarium certificate (``sim.filter = "robotarium"``) keeps its own gains.
    """

    alpha: float = key(1.0, type="number", unit="1/time", range="> 0", convert=cv.positive,
        provenance="assumption cbf-alpha",
        meaning="Class-K gain alpha; the paper gives no value.")
    d_min: float | None = key(None, type="number", unit="length", range="> 0",
        convert=cv.positive, provenance="assumption cbf-d-min", default_text="none",
        meaning="Robot-robot safety distance; when absent, two robot radii.")
    variant: str = key("centralised", type="string", unit="-", range="one of the allowed values",
        convert=cv.choice(CBF_VARIANTS), provenance="assumption cbf-qp",
        meaning=("How the QP is posed. `\"centralised\"`: one joint QP over all robots, one row "
                 "per pair (the form for which dh/dt + alpha h >= 0 holds for a pair whose "
                 "robots both move). `\"decentralised\"`: one QP per robot, each taking half of "
                 "every pair's alpha h. `\"per-robot\"`: §2.6 literally, one QP per robot over "
                 "its own u_i with the full grad_i h^T u_i + alpha h >= 0 for every other "
                 "robot, so a pair may close at twice the joint rate."))


@dataclass(frozen=True)
class Checks:
    """Robotarium-style validity checks applied to a run.

    Two robots collide when the points ``collision_point_offset`` ahead of them come within
    ``collision_distance``; a robot centre outside ``bounds`` is a boundary error.
    """

    collision_distance: float = key(0.135, type="number", unit="length", range=">= 0",
        convert=cv.nonnegative, provenance="assumption implementation",
        meaning="Two robots collide when their check points come closer than this.")
    collision_point_offset: float = key(0.025, type="number", unit="length", range=">= 0",
        convert=cv.nonnegative, provenance="assumption implementation",
        meaning="The check point of a robot is this far ahead of its centre.")
    bounds: tuple[float, float, float, float] = key((-1.6, 1.6, -1.0, 1.0),
        type="array of 4 numbers", unit="length", range="xmin < xmax, ymin < ymax",
        convert=cv.bounds, provenance="§1.4",
        meaning="A robot centre outside `[xmin, xmax, ymin, ymax]` is a boundary violation.")


@dataclass(frozen=True)
class Scenario:
    """One validated scenario.

    Build it with :func:`apfcheck.scenario.load_scenario` or :func:`apfcheck.scenario.parse`;
    direct construction skips validation.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario, loads_scenario
    >>> s = load_scenario("paper")
    >>> s.robots.count, len(s.trees), len(s.fires)
    (5, 2, 3)
    >>> s.preset, loads_scenario('name = "paper"').preset  # a name is not an identity
    ('paper', None)
    """

    name: str = key(type="string", unit="-", range="non-empty", convert=cv.text,
        provenance="file",
        meaning="Name shown in reports and outputs. Nothing in apfcheck depends on it.")
    description: str = key("", type="string", unit="-", range="any", convert=cv.text,
        provenance="file",
        meaning="Free text.")
    assumptions: tuple[Assumption, ...] = ()
    arena: Arena = field(default_factory=Arena)
    potential: Potential = field(default_factory=Potential)
    trees: tuple[Tree, ...] = ()
    fires: tuple[Fire, ...] = ()
    dock: Dock = field(default_factory=Dock)
    robots: Robots = field(default_factory=Robots)
    energy: Energy = field(default_factory=Energy)
    fire: FireRules = field(default_factory=FireRules)
    sim: Sim = field(default_factory=Sim)
    checks: Checks = field(default_factory=Checks)
    lyapunov: tuple[Lyapunov, ...] = ()
    #: The shipped preset this scenario was loaded as (``"paper"``, ``"paper-code"``), else
    #: None.  Set only by :func:`~apfcheck.scenario.load_scenario` when given a preset *name*:
    #: it is not a TOML key (so no file can claim it), it is never dumped, it takes no part in
    #: equality, and ``dataclasses.replace`` drops it (a modified copy is not the preset).
    preset: str | None = field(default=None, init=False, compare=False, repr=False)
    #: The file this scenario was read from, as given to ``load_scenario``; None for presets
    #: and parsed text.  Not a TOML key either; reports use it to point back at the file.
    source: str | None = field(default=None, init=False, compare=False, repr=False)
    cbf: Cbf = field(default_factory=Cbf)
    #: Keys the source text fixes (``[[fixed]]``) and labelled design variants (``[[variants]]``).
    fixed: tuple[Fixed, ...] = ()
    variants: tuple[Variant, ...] = ()

    @property
    def cbf_d_min(self) -> float:
        """Robot-robot safety distance of the linear CBF: ``cbf.d_min`` or two robot radii."""
        return 2 * self.robots.radius if self.cbf.d_min is None else self.cbf.d_min

    @property
    def energy_reference(self) -> float:
        """E_ref of eq. (28): ``energy.reference`` or the low-battery threshold."""
        e = self.energy
        return e.low_threshold if e.reference is None else e.reference

    def assumption(self, assumption_id: str) -> Assumption:
        """The assumption called ``assumption_id``.

        Raises
        ------
        KeyError
            If the scenario has no such assumption.
        """
        for a in self.assumptions:
            if a.id == assumption_id:
                return a
        raise KeyError(assumption_id)

    @property
    def step_length(self) -> float:
        """Largest distance one robot can move in one step, ``max_speed * dt``."""
        return self.robots.max_speed * self.sim.dt


#: The TOML table each section dataclass fills; trees and fires are one key each (the layout).
SECTIONS: dict[str, type] = {
    "arena": Arena, "potential": Potential, "dock": Dock, "robots": Robots, "energy": Energy,
    "fire": FireRules, "sim": Sim, "checks": Checks, "cbf": Cbf,
}

#: The layout arrays: a read of any tree or fire is a read of the key ``"trees"`` or ``"fires"``.
LAYOUT: dict[str, type] = {"trees": Tree, "fires": Fire}


def scenario_keys() -> tuple[str, ...]:
    """Every scenario key a check can read, as :mod:`apfcheck.scenario.tracing` records them.

    Dotted ``section.field`` keys, plus ``"trees"`` and ``"fires"`` for the layout (a read of
    any tree or fire is a read of the layout).  The census covers exactly these.

    Examples
    --------
    >>> keys = scenario_keys()
    >>> "sim.dt" in keys and "trees" in keys and "name" not in keys
    True
    """
    from dataclasses import fields as _fields

    out = [f"{section}.{f.name}" for section, cls in SECTIONS.items() for f in _fields(cls)]
    return tuple(sorted([*out, "trees", "fires"]))
