"""Report figures: the paper's Fig. 1-4 and apfcheck's own, per scenario of an audit.

:func:`build_figures` turns an :class:`~apfcheck.claims.AuditResult` into a :class:`FigureSet`
of SVG texts, computed by :mod:`.data` and drawn by :mod:`.plots` (nothing else mixes the
two).  A figure whose data cannot be computed (a subsystem missing from the build, a scenario
without TOML) is kept in the set with the reason, so reports can say what is missing and why.
This package must not write files; :mod:`apfcheck.report.write` does.

>>> from apfcheck.claims import AuditResult
>>> audit = AuditResult("0.1.0", "quick", 1, ("paper",), (), "2024-01-01T00:00:00+00:00")
>>> figures = build_figures(audit)
>>> [f.unavailable for f in figures.figures][:1]
['the audit recorded no scenario TOML for paper']
"""

from __future__ import annotations

import functools
import hashlib
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

from apfcheck.errors import InvalidArgument
from apfcheck.report.figures import data, plots
from apfcheck.report.figures.data import Unavailable

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from apfcheck.claims import AuditResult

__all__ = [
    "FIGURE_KINDS",
    "FigureSet",
    "RenderedFigure",
    "build_figures",
    "clear_figure_cache",
    "data",
    "plots",
]

#: Per-scenario figures in report order: (kind, title, what the caption says it shows).
FIGURE_KINDS = (
    ("vector-field", "Fig. 1: vector field of -grad U",
     "Arrows show the direction of the APF force -grad U for one robot heading to {goal}; "
     "colour is log10 of its magnitude. Dotted circles are the influence radii rho0."),
    ("contour", "Fig. 2: contour of U",
     "Filled contours of the potential U for one robot heading to {goal}, clipped at its "
     "95th percentile so the repulsive poles do not flatten the rest."),
    ("surface", "Fig. 3: surface of U",
     "The same clipped potential as a 3-D surface, on a coarser grid."),
    ("trajectories", "Fig. 4: trajectories",
     "One simulated run of the scenario with its own seed, horizon and filter: squares are "
     "starts, circles ends."),
    ("basins", "Basins of attraction",
     "Which critical point each start converges to under gradient flow towards {goal}."),
    ("battery-fire", "Battery and fire intensity over time",
     "Battery of each robot and intensity of each fire in the same simulated run, with the "
     "low-battery and fire-out thresholds."),
    ("barrier", "Minimum barrier value over time",
     "The smallest barrier value h over every robot and constraint at each step of the same "
     "run; below zero a safety constraint is violated."),
)

_CRITICAL_NOTE = {
    "vector-field", "contour", "surface", "basins",
}


@dataclass(frozen=True)
class RenderedFigure:
    """One figure of the report, drawn or with the reason it is not.

    Parameters
    ----------
    key
        Unique, file-name-safe key, e.g. ``paper-contour``; the file is ``key + ".svg"``.
    scenario
        Name of the audit scenario it belongs to.
    kind
        One of :data:`FIGURE_KINDS`, or ``counterexample``.
    title, caption
        Text shown with the figure (captions may name the goal and the critical points).
    svg
        SVG text, or None when unavailable.
    unavailable
        Why the figure could not be drawn, or None.
    claim_id
        For a counterexample, the claim it refutes.
    """

    key: str
    scenario: str
    kind: str
    title: str
    caption: str
    svg: str | None = None
    unavailable: str | None = None
    claim_id: str | None = None

    @property
    def filename(self) -> str:
        """File name under the report's ``figures/`` folder."""
        return f"{self.key}.svg"


@dataclass(frozen=True)
class FigureSet:
    """Every figure of one audit, in report order."""

    figures: tuple[RenderedFigure, ...] = ()

    def __iter__(self) -> Iterator[RenderedFigure]:
        return iter(self.figures)

    def for_scenario(self, scenario: str) -> tuple[RenderedFigure, ...]:
        """Figures of one scenario (counterexamples included)."""
        return tuple(f for f in self.figures if f.scenario == scenario)

    def for_claim(self, claim_id: str, scenario: str) -> tuple[RenderedFigure, ...]:
        """Counterexample figures of one claim on one scenario."""
        return tuple(f for f in self.figures
                     if f.claim_id == claim_id and f.scenario == scenario)

    def files(self) -> dict[str, str]:
        """``{file name: SVG text}`` of the drawn figures."""
        return {f.filename: f.svg for f in self.figures if f.svg is not None}


def build_figures(audit: AuditResult, *, grid: int = 101, basin_grid: int = 41) -> FigureSet:
    """Compute and draw every figure of ``audit``.

    Each scenario is rebuilt from the TOML the audit recorded, so the figures show exactly
    the scenarios the claims ran on.  Data is cached per scenario TOML within the process, so
    rendering the Markdown and HTML reports of one run computes it once.

    Parameters
    ----------
    audit
        The run.
    grid
        Grid points per axis for U and -grad U (at least 5).
    basin_grid
        Starts per axis for the basins map.

    Raises
    ------
    InvalidArgument
        If ``grid`` or ``basin_grid`` is not an int >= 5.
    """
    for name, value in (("grid", grid), ("basin_grid", basin_grid)):
        if not isinstance(value, int) or isinstance(value, bool) or value < 5:
            raise InvalidArgument(f"{name} must be an int >= 5, got {name}={value!r}")
    keys = _Keys()
    figures: list[RenderedFigure] = []
    for name in audit.scenarios:
        toml = (audit.scenario_info.get(name) or {}).get("toml")
        prefix = keys.scenario_prefix(name)
        if not toml:
            reason = f"the audit recorded no scenario TOML for {name}"
            figures += [RenderedFigure(f"{prefix}-{kind}", name, kind, title, "",
                                       unavailable=reason)
                        for kind, title, _ in FIGURE_KINDS]
            continue
        figures += _scenario_figures(name, prefix, _ScenarioData.of(toml, grid, basin_grid))
    for index, cx in enumerate(data.counterexamples(audit), start=1):
        figures.append(_counterexample_figure(cx, f"{keys.scenario_prefix(cx.scenario)}"
                                                  f"-counterexample-{index}"))
    return FigureSet(tuple(figures))


def clear_figure_cache() -> None:
    """Forget the figure data computed so far in this process (tests swap the subsystems)."""
    _ScenarioData.of.cache_clear()


@dataclass(frozen=True)
class _ScenarioData:
    """Everything the per-scenario figures need, computed once per scenario TOML."""

    layout: data.SceneLayout | Unavailable
    field: data.FieldData | Unavailable
    critical: data.CriticalPoints | Unavailable
    basins: data.BasinData | Unavailable
    sim: data.SimData | Unavailable

    @staticmethod
    @functools.lru_cache(maxsize=8)
    def of(toml: str, grid: int, basin_grid: int) -> _ScenarioData:
        from apfcheck.scenario import loads_scenario

        try:
            scenario = loads_scenario(toml)
        except Exception as exc:
            reason = Unavailable(f"the recorded scenario TOML does not load: {exc}")
            return _ScenarioData(reason, reason, reason, reason, reason)
        goal, label = data.default_goal(scenario)
        critical, basins = data.equilibria_data(scenario, goal, basin_grid=basin_grid)
        return _ScenarioData(
            layout=data.scene_layout(scenario),
            field=data.field_data(scenario, goal, goal_label=label, n=grid),
            critical=critical,
            basins=basins,
            sim=data.sim_data(scenario),
        )


def _scenario_figures(name: str, prefix: str, d: _ScenarioData) -> list[RenderedFigure]:
    goal = d.field.goal_label if isinstance(d.field, data.FieldData) else "the goal"
    critical_note = _critical_note(d.critical)
    draw: dict[str, tuple[tuple[object, ...], Callable[[], Figure]]] = {
        "vector-field": ((d.layout, d.field),
                         lambda: plots.vector_field_figure(d.layout, d.field, d.critical)),
        "contour": ((d.layout, d.field),
                    lambda: plots.contour_figure(d.layout, d.field, d.critical)),
        "surface": ((d.field,), lambda: plots.surface_figure(d.field, d.critical)),
        "trajectories": ((d.layout, d.sim), lambda: plots.trajectories_figure(d.layout, d.sim)),
        "basins": ((d.layout, d.basins),
                   lambda: plots.basins_figure(d.layout, d.basins, d.critical)),
        "battery-fire": ((d.sim,), lambda: plots.battery_fire_figure(d.sim)),
        "barrier": ((d.sim,), lambda: plots.barrier_figure(d.sim)),
    }
    out = []
    for kind, title, caption in FIGURE_KINDS:
        text = caption.format(goal=goal)
        if kind in _CRITICAL_NOTE:
            text += " " + critical_note
        needs, make = draw[kind]
        missing = next((n.reason for n in needs if isinstance(n, Unavailable)), None)
        if missing is None and kind == "barrier" and d.sim.min_barrier is None:
            missing = "the simulated run reported no barrier values"
        key = f"{prefix}-{kind}"
        if missing is not None:
            out.append(RenderedFigure(key, name, kind, title, text, unavailable=missing))
        else:
            out.append(_drawn(key, name, kind, title, text, make))
    return out


def _counterexample_figure(cx: data.Counterexample, key: str) -> RenderedFigure:
    which = "corrected statement of " if cx.corrected else ""
    title = f"Counterexample to {which}{cx.claim_id}"
    caption = (f"The trajectory witness of {which}{cx.claim_id} on {cx.scenario}, replayed from "
               f"its own scenario TOML up to step {cx.step}; the robots it names are circled.")
    reason = next((n.reason for n in (cx.layout, cx.sim) if isinstance(n, Unavailable)), None)
    if reason is not None:
        return RenderedFigure(key, cx.scenario, "counterexample", title, caption,
                              unavailable=reason, claim_id=cx.claim_id)
    drawn = _drawn(key, cx.scenario, "counterexample", title, caption,
                   lambda: plots.counterexample_figure(cx))
    return RenderedFigure(drawn.key, drawn.scenario, drawn.kind, drawn.title, drawn.caption,
                          svg=drawn.svg, unavailable=drawn.unavailable, claim_id=cx.claim_id)


def _drawn(key: str, name: str, kind: str, title: str, caption: str,
           make: Callable[[], Figure]) -> RenderedFigure:
    try:
        svg = plots.svg_text(make())
    except Exception as exc:
        # A drawing bug must show in the report, not take the whole report down with it.
        return RenderedFigure(key, name, kind, title, caption,
                              unavailable=f"drawing failed: {type(exc).__name__}: {exc}")
    return RenderedFigure(key, name, kind, title, caption, svg=svg)


def _critical_note(critical: data.CriticalPoints | Unavailable) -> str:
    if isinstance(critical, Unavailable):
        return f"Critical points are not marked: {critical.reason}."
    counts: dict[str, int] = {}
    for cp in critical.points:
        if cp.certified:
            counts[cp.type] = counts.get(cp.type, 0) + 1
    uncertified = sum(not cp.certified for cp in critical.points)
    marked = ", ".join(f"{n} {kind}" for kind, n in counts.items()) or "none"
    text = f"Certified critical points marked by type: {marked}."
    if uncertified:
        text += f" {uncertified} uncertified candidates are drawn hollow."
    if critical.complete is False:
        text += " The search did not cover every box (complete = false)."
    return text


class _Keys:
    """File-name-safe, unique prefixes for scenario names (which are user text)."""

    def __init__(self) -> None:
        self._prefixes: dict[str, str] = {}

    def scenario_prefix(self, name: str) -> str:
        if name in self._prefixes:
            return self._prefixes[name]
        slug = re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")[:40] or "scenario"
        if slug != name or slug in self._prefixes.values():
            slug = f"{slug}-{hashlib.sha256(name.encode()).hexdigest()[:8]}"
        self._prefixes[name] = slug
        return slug
