"""Hypothesis strategies that draw valid scenarios around a base scenario.

Every drawn scenario goes through :func:`apfcheck.scenario.parse`, so it is as validated as a
user's file; draws that fail validation (overlapping starts) are rejected, never repaired
silently.  Starts are always written out explicitly, so a drawn scenario replays on its own.
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterable

from hypothesis import reject
from hypothesis import strategies as st

from apfcheck.errors import InvalidArgument, InvalidScenario
from apfcheck.scenario import Scenario, dumps_scenario, initial_positions, parse

__all__ = ["VARY", "scenarios"]

#: What a strategy may vary: start positions, batteries, tree layout, APF gains, the time
#: step (a factor of the base dt in [1/4, 4]) and the number of robots.
VARY = ("starts", "battery", "trees", "gains", "dt", "robots")


def scenarios(base: Scenario, *, vary: Iterable[str] = ("starts", "battery"),
              max_robots: int = 8, max_trees: int = 5) -> st.SearchStrategy[Scenario]:
    """Scenarios equal to ``base`` except for the aspects named in ``vary``.

    Parameters
    ----------
    base
        The scenario to perturb.
    vary
        A subset of :data:`VARY`.
    max_robots, max_trees
        Upper bounds when ``robots`` / ``trees`` vary.

    Examples
    --------
    >>> from hypothesis import find
    >>> from apfcheck.scenario import load_scenario
    >>> s = find(scenarios(load_scenario("paper")), lambda s: True)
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
    starts0 = [list(map(float, p)) for p in initial_positions(base)]

    @st.composite
    def draw(pick) -> Scenario:
        doc = tomllib.loads(dumps_scenario(base))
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
            doc["robots"]["positions"] = [
                [xmin + (c % cols) * wx + r + fx * (wx - 2 * r),
                 ymin + (c // cols) * wy + r + fy * (wy - 2 * r)]
                for c, (fx, fy) in zip(cells, offsets, strict=True)]
        else:
            doc["robots"]["positions"] = starts0
        low = base.energy.low_threshold
        top = base.energy.recharge_to
        if "battery" in vary or n != base.robots.count:
            doc["robots"]["battery"] = pick(
                st.lists(st.floats(max(low * 0.5, 0.5), top), min_size=n, max_size=n),
                label="battery")
        doc["robots"]["count"] = n
        if "trees" in vary:
            trees = pick(st.lists(st.tuples(st.floats(xmin, xmax), st.floats(ymin, ymax),
                                                 st.floats(0.02, 0.12)), max_size=max_trees),
                              label="trees")
            doc["trees"] = [{"center": [x, y], "radius": rad} for x, y, rad in trees]
            if not trees:
                doc.pop("trees", None)
        if "gains" in vary:
            doc["potential"]["k_att"] = pick(st.floats(0.1, 5.0), label="k_att")
            doc["potential"]["k_rep"] = pick(st.floats(0.0, 2.0), label="k_rep")
        if "dt" in vary:
            doc["sim"]["dt"] = base.sim.dt * pick(st.floats(0.25, 4.0), label="dt factor")
        doc["name"] = f"{base.name}-drawn"
        try:
            return parse(doc)
        except InvalidScenario:
            reject()

    return draw()
