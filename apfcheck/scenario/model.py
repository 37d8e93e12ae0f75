"""Frozen dataclasses describing one scenario: arena, potential, bodies, robots, energy, sim.

This module owns the *shape* of a scenario and nothing else. Parsing and validation live in
:mod:`apfcheck.scenario.io`; the dataclasses here only hold already-validated values, so every
other module may trust them.  Field names are the TOML keys of docs/scenario.md and are the
same everywhere in apfcheck (``k_att``, ``k_rep``, ``rho0``, ``max_speed``, ``dt``, ``seed``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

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
    "Lyapunov",
    "Potential",
    "Reading",
    "Robots",
    "Scenario",
    "Sim",
    "Table",
    "Tree",
    "Variant",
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

    id: str
    text: str
    readings: tuple[Reading, ...] = ()
    keys: tuple[str, ...] = ()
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

    source: str
    quote: str
    set: tuple[tuple[str, object], ...]  # the TOML key; ``overrides`` as for a reading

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

    name: str
    text: str
    set: tuple[tuple[str, object], ...]  # the TOML key; ``overrides`` as for a reading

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

    bounds: tuple[float, float, float, float] = (-1.0, 1.0, -1.0, 1.0)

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

    k_att: float = 1.0
    k_rep: float = 0.3
    rho0: float = 0.2
    distance: str = "center"
    robots_repel: bool = True
    fires_repel: bool = False
    fire_rho0: tuple[float, ...] = (0.2,)
    # Potential families (docs/scenario.md; formulas in apfcheck.potential.families). The
    # defaults are the paper's eq. (18) and eq. (2); a family's own parameters are None
    # unless that family is chosen.
    attractive: str = "quadratic"
    switch_distance: float | None = None
    repulsive: str = "khatib"
    n: float | None = None
    gain: float | None = None
    length: float | None = None
    kappa: float | None = None
    expression: str | None = None


@dataclass(frozen=True)
class Lyapunov:
    """A Lyapunov candidate to check along the closed loop (claim ``lyapunov.decrease``).

    ``expression`` is in the state variables (``x, y`` and, for the unicycle, ``theta``),
    the goal ``gx, gy`` and the potential ``U``. ``region`` is a box ``(xmin, xmax, ymin,
    ymax)``; ``None`` means the arena. ``goal`` is the point the robot is driven to; ``None``
    means the dock.
    """

    id: str
    expression: str
    dynamics: str = "single-integrator"
    region: tuple[float, float, float, float] | None = None
    goal: tuple[float, float] | None = None


@dataclass(frozen=True)
class Tree:
    """An unburnt tree: a static circular obstacle."""

    center: tuple[float, float]
    radius: float = 0.05


@dataclass(frozen=True)
class Fire:
    """A burning tree. ``radius`` is the extinguishing range, not a body."""

    center: tuple[float, float]
    radius: float = 0.21
    intensity: float = 1.0


@dataclass(frozen=True)
class Dock:
    """The charging dock; a low robot within ``radius`` of ``center`` recharges."""

    center: tuple[float, float] = (0.9, -0.9)
    radius: float = 0.1


@dataclass(frozen=True)
class Robots:
    """The team. ``positions`` is ``None`` when starts are sampled from ``Sim.seed``.

    ``max_speed`` is per unit time, so one step moves at most ``max_speed * dt``.
    The wheel and angular limits only apply to ``dynamics="unicycle"``.
    """

    count: int = 5
    battery: tuple[float, ...] = (95.0, 90.0, 95.0, 55.0, 85.0)
    positions: tuple[tuple[float, float], ...] | None = None
    headings: tuple[float, ...] | None = None
    """Initial headings in radians (unicycles); ``None`` draws them from ``Sim.seed``."""
    radius: float = 0.055
    max_speed: float = 0.1
    dynamics: str = "single_integrator"
    projection_distance: float = 0.05
    max_angular_speed: float = float(np.pi)
    max_wheel_speed: float = 12.5
    wheel_radius: float = 0.016
    base_length: float = 0.105
    wheel_round_trip: bool = True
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

    decay_per_step: float = 0.025
    low_threshold: float = 25.0
    recharge_to: float = 100.0
    reference: float | None = None
    distance_cost: float = 0.0
    obstacle_cost: float = 0.0
    extinguish_cost: float = 0.0
    recharge_order: str = "before-fires"


@dataclass(frozen=True)
class FireRules:
    """How fires burn down. ``pause_when_any_low`` is the published script's freeze:
    no fire shrinks while any robot is below the low-battery threshold.  ``burn = "every"``
    lowers every burning fire with a robot in its radius; ``"current"`` only the first fire
    still burning, in list order (the published script's ``fires[fire_index]``)."""

    reduction_rate: float = 0.001
    threshold: float = 0.01
    pause_when_any_low: bool = False
    burn: str = "every"


@dataclass(frozen=True)
class Sim:
    """Run control: horizon, step, seed, allocation rule, safety filter and idle rule.

    ``idle = "stop"`` gives an idle robot (no fire to fight) ``u = 0``; ``"avoid"`` keeps the
    repulsive part of its APF force (no attraction).  A depleted robot always holds still.
    ``zone_test`` says which control points a step's fire-zone and dock tests use: those after
    the step's motion (``"post-step"``) or those it started from (``"pre-step"``, the
    published script).
    """

    steps: int = 3000
    dt: float = 1.0
    seed: int = 42
    allocation: str = "nearest-energy"
    filter: str = "none"
    startup_steps: int = 0
    stop_when_fires_out: bool = False
    startup_targets: tuple[tuple[float, float], ...] | None = None
    """Start-up phase goals, one per robot; ``None`` draws them from ``seed``."""
    engine: str = "apfcheck"
    idle: str = "stop"
    zone_test: str = "post-step"


@dataclass(frozen=True)
class Cbf:
    """Gains of the linear CBF form ``grad h^T u + alpha h >= 0`` (paper §2.6 gives none).

    ``alpha`` is per unit time; ``d_min`` is the robot-robot safety distance, ``None`` for two
    robot radii.  ``variant`` poses the QP: ``"centralised"`` (one joint QP over all robots),
    ``"decentralised"`` (one QP per robot, half of every pair's ``alpha h`` each) or
    ``"per-robot"`` (§2.6 literally: one QP per robot, the full ``alpha h`` each).  The
    Robotarium certificate (``sim.filter = "robotarium"``) keeps its own gains.
    """

    alpha: float = 1.0
    d_min: float | None = None
    variant: str = "centralised"


@dataclass(frozen=True)
class Checks:
    """Robotarium-style validity checks applied to a run.

    Two robots collide when the points ``collision_point_offset`` ahead of them come within
    ``collision_distance``; a robot centre outside ``bounds`` is a boundary error.
    """

    collision_distance: float = 0.135
    collision_point_offset: float = 0.025
    bounds: tuple[float, float, float, float] = (-1.6, 1.6, -1.0, 1.0)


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

    name: str
    description: str = ""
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
