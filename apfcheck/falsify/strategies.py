"""Hypothesis strategies that draw valid scenarios around a base scenario.

Every drawn scenario goes through :func:`apfcheck.scenario.derive`, so it is as validated as a
user's file; draws that fail validation (overlapping starts) are rejected, never repaired
silently.  Starts are always written out explicitly, so a drawn scenario replays on its own.
"""

from __future__ import annotations

from collections.abc import Iterable

from hypothesis import reject
from hypothesis import strategies as st

from apfcheck.errors import InvalidArgument, InvalidScenario
from apfcheck.scenario import Scenario, derive, initial_positions

__all__ = ["GAINS", "GAIN_FACTORS", "VARY", "default_gain_bounds", "scenarios",
           "validate_gain_bounds"]

#: What a strategy may vary: start positions, batteries, tree layout, APF gains (within
#: declared bounds, see :func:`default_gain_bounds`), the time step (a factor of the base dt in
#: [1/4, 4]) and the number of robots.
VARY = ("starts", "battery", "trees", "gains", "dt", "robots")

#: The gains ``vary="gains"`` draws.
GAINS = ("k_att", "k_rep")

#: Default bounds of a drawn gain, as factors of the base scenario's value: a counterexample
#: must stay a variant of the controller under study (``k_rep = 0`` switches repulsion off and
#: proves nothing about it).
GAIN_FACTORS = (0.5, 2.0)


def default_gain_bounds(base: Scenario) -> dict[str, tuple[float, float]]:
    """Bounds of each gain when none are declared: ``GAIN_FACTORS`` times the base value.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> default_gain_bounds(load_scenario("paper"))
    {'k_att': (0.5, 2.0), 'k_rep': (0.15, 0.6)}
    """
    lo, hi = GAIN_FACTORS
    return {g: (getattr(base.potential, g) * lo, getattr(base.potential, g) * hi) for g in GAINS}


def validate_gain_bounds(bounds, base: Scenario) -> dict[str, tuple[float, float]]:
    """Check declared gain bounds and fill the missing gains with the defaults.

    Every bound must be finite with ``0 < lo <= hi`` (``k_att`` must stay positive for the
    scenario to be valid, and ``k_rep = 0`` is no controller with repulsion at all).

    Raises
    ------
    InvalidArgument
        On an unknown gain or a bad interval, naming it.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> validate_gain_bounds({"k_rep": (0.2, 0.4)}, load_scenario("paper"))["k_rep"]
    (0.2, 0.4)
    >>> validate_gain_bounds({"k_rep": (0.0, 1.0)}, load_scenario("paper"))
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: gain bounds: k_rep needs 0 < lo <= hi, got (0.0, 1.0)
    """
    import math

    out = default_gain_bounds(base)
    if bounds is None:
        return out
    if not hasattr(bounds, "items"):
        raise InvalidArgument(f"gain bounds must be a mapping gain -> (lo, hi), got {bounds!r}")
    for name, pair in bounds.items():
        if name not in GAINS:
            raise InvalidArgument(f"gain bounds: unknown gain {name!r} (gains: {', '.join(GAINS)})")
        try:
            lo, hi = (float(v) for v in pair)
        except (TypeError, ValueError):
            raise InvalidArgument(f"gain bounds: {name} must be a pair (lo, hi), "
                                  f"got {pair!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
            raise InvalidArgument(f"gain bounds: {name} needs 0 < lo <= hi, got {(lo, hi)!r}")
        out[name] = (lo, hi)
    return out


def scenarios(base: Scenario, *, vary: Iterable[str] = ("starts", "battery"),
              max_robots: int = 8, max_trees: int = 5,
              gain_bounds=None) -> st.SearchStrategy[Scenario]:
    """Scenarios equal to ``base`` except for the aspects named in ``vary``.

    Parameters
    ----------
    base
        The scenario to perturb.
    vary
        A subset of :data:`VARY`.
    max_robots, max_trees
        Upper bounds when ``robots`` / ``trees`` vary.
    gain_bounds
        ``{gain: (lo, hi)}`` for ``vary="gains"``; gains not listed keep
        :func:`default_gain_bounds`.  See :func:`validate_gain_bounds`.

    Examples
    --------
    >>> from hypothesis import Phase, find, settings
    >>> from apfcheck.scenario import load_scenario
    >>> once = settings(phases=[Phase.generate], database=None)  # the first draw, unshrunk
    >>> s = find(scenarios(load_scenario("paper")), lambda s: True, settings=once)
    >>> s.robots.count, s.robots.positions is not None
    (5, True)
    """
    if not isinstance(base, Scenario):
        raise InvalidArgument(f"base must be a Scenario, got {type(base).__name__}")
    vary = tuple(vary)
    unknown = [v for v in vary if v not in VARY]
    if unknown:
        raise InvalidArgument(f"vary must be a subset of {VARY}, got vary={vary!r}")
    if not (isinstance(max_robots, int) and max_robots >= 1):
        raise InvalidArgument(f"max_robots must be a positive int, got max_robots={max_robots!r}")
    if not (isinstance(max_trees, int) and max_trees >= 0):
        raise InvalidArgument(f"max_trees must be a non-negative int, got max_trees={max_trees!r}")
    bounds = validate_gain_bounds(gain_bounds, base)
    starts0 = [list(map(float, p)) for p in initial_positions(base)]

    @st.composite
    def draw(pick) -> Scenario:
        # The draw is a set of overrides of the base, derived and validated as a file is.
        doc: dict = {}
        xmin, xmax, ymin, ymax = base.arena.bounds
        r = base.robots.radius
        n = base.robots.count
        if "robots" in vary:
            n = pick(st.integers(1, max_robots), label="robots")
        if "starts" in vary or n != base.robots.count:
            # One robot per cell of a grid whose cells exceed a body diameter, placed inside
            # its cell with a margin of r: bodies never overlap, so draws are rarely rejected
            # (only when a start lands on a tree).
            cols = max(1, int((xmax - xmin) // (4 * r)))
            rows = max(1, int((ymax - ymin) // (4 * r)))
            if n > cols * rows:
                reject()
            wx, wy = (xmax - xmin) / cols, (ymax - ymin) / rows
            cells = pick(st.lists(st.integers(0, cols * rows - 1), min_size=n, max_size=n,
                                  unique=True), label="start cells")
            offsets = pick(st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1)), min_size=n,
                                    max_size=n), label="start offsets")
            doc["robots.positions"] = [
                [xmin + (c % cols) * wx + r + fx * (wx - 2 * r),
                 ymin + (c // cols) * wy + r + fy * (wy - 2 * r)]
                for c, (fx, fy) in zip(cells, offsets, strict=True)]
        else:
            doc["robots.positions"] = starts0
        low = base.energy.low_threshold
        top = base.energy.recharge_to
        if "battery" in vary or n != base.robots.count:
            doc["robots.battery"] = pick(
                st.lists(st.floats(max(low * 0.5, 0.5), top), min_size=n, max_size=n),
                label="battery")
        doc["robots.count"] = n
        if "trees" in vary:
            trees = pick(st.lists(st.tuples(st.floats(xmin, xmax), st.floats(ymin, ymax),
                                                 st.floats(0.02, 0.12)), max_size=max_trees),
                              label="trees")
            doc["trees"] = [{"center": [x, y], "radius": rad} for x, y, rad in trees]
        if "gains" in vary:
            for gain in GAINS:
                lo, hi = bounds[gain]
                doc[f"potential.{gain}"] = pick(st.floats(lo, hi), label=gain)
        if "dt" in vary:
            doc["sim.dt"] = base.sim.dt * pick(st.floats(0.25, 4.0), label="dt factor")
        doc["name"] = f"{base.name}-drawn"
        try:
            return derive(base, doc, validate_readings=True)
        except InvalidScenario:
            reject()

    return draw()
