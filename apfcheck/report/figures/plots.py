"""Drawing report figures with matplotlib, and writing them as deterministic SVG.

This module owns how figure data looks: markers per critical-point type, colour maps, axes.
It must not compute anything a reader could mistake for a result (no potentials, no
simulations); every array comes from :mod:`apfcheck.report.figures.data`.  It never touches
pyplot's global state: figures are plain :class:`matplotlib.figure.Figure` objects, drawn under
a fixed style so a user's matplotlibrc cannot change the committed report.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterator, Sequence
from typing import Any

import matplotlib
import matplotlib.style
import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle

from apfcheck.report.figures.data import (
    BasinData,
    Counterexample,
    CriticalPoints,
    FieldData,
    SceneLayout,
    SimData,
    Unavailable,
)

__all__ = [
    "MARKERS",
    "barrier_figure",
    "basins_figure",
    "battery_fire_figure",
    "contour_figure",
    "counterexample_figure",
    "fixed_style",
    "surface_figure",
    "svg_text",
    "trajectories_figure",
    "vector_field_figure",
]

#: Marker and colour per critical-point type; uncertified points are drawn hollow.
MARKERS = {
    "minimum": ("o", "#1a9850"),
    "saddle": ("X", "#f46d43"),
    "maximum": ("^", "#d73027"),
    "degenerate": ("D", "#7b3294"),
    "undecided": ("s", "#636363"),
}

#: Style every figure is drawn and saved under.  ``svg.hashsalt`` fixes the ids matplotlib
#: would otherwise draw at random, and text becomes paths so no font is ever fetched.
_STYLE = {
    "svg.hashsalt": "apfcheck-report",
    "svg.fonttype": "path",
    "svg.image_inline": True,
    "font.size": 8.0,
    "axes.titlesize": 9.0,
    "figure.dpi": 100.0,
    # Dense artists (arrows, filled contours, surfaces) are embedded as PNG at this
    # resolution; axes and text stay vector.  It keeps each figure near 100 kB, not 500 kB.
    "savefig.dpi": 130.0,
    "path.simplify": True,
}

_QUIVER_ARROWS = 24
_SURFACE_POINTS = 41
_ROBOT_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2",
                 "#17becf", "#bcbd22", "#7f7f7f", "#d62728")


@contextlib.contextmanager
def fixed_style() -> Iterator[None]:
    """Draw and save under matplotlib's defaults plus :data:`_STYLE`, whatever rc is active."""
    with matplotlib.style.context("default"), matplotlib.rc_context(_STYLE):
        yield


def svg_text(fig: Figure) -> str:
    """Return ``fig`` as SVG text that is byte-identical from run to run.

    Examples
    --------
    >>> with fixed_style():
    ...     fig = Figure(figsize=(1, 1))
    ...     _ = fig.add_subplot().plot([0, 1], [0, 1])
    ...     a, b = svg_text(fig), svg_text(fig)
    >>> a == b and a.lstrip().startswith("<?xml")
    True
    """
    buffer = io.StringIO()
    with fixed_style():
        # No date and a fixed creator: a regenerated report differs only where results differ.
        fig.savefig(buffer, format="svg", bbox_inches="tight",
                    metadata={"Date": None, "Creator": "apfcheck"})
    return buffer.getvalue()


# -- maps of U --------------------------------------------------------------------------


@contextlib.contextmanager
def _map_of_u(layout: SceneLayout, goal: tuple[float, float],
              critical: CriticalPoints | Unavailable, title: str) -> Iterator[tuple[Figure, Any]]:
    """A map over the arena: the body draws its layer on the axes given, then the scene, the
    critical points and ``title`` go on top."""
    with fixed_style():
        fig = Figure(figsize=(5.6, 5.0))
        ax = fig.add_subplot()
        yield fig, ax
        _draw_scene(ax, layout, goal=goal)
        _draw_critical(ax, critical)
        ax.set_title(title)
        _finish_map(ax, layout)


def vector_field_figure(layout: SceneLayout, field: FieldData,
                        critical: CriticalPoints | Unavailable) -> Figure:
    """Paper Fig. 1: arrows of -grad U (direction; colour is log10 of the magnitude)."""
    title = f"-grad U, goal = {field.goal_label}"
    with _map_of_u(layout, field.goal, critical, title) as (fig, ax):
        step_x = max(1, field.x.size // _QUIVER_ARROWS)
        step_y = max(1, field.y.size // _QUIVER_ARROWS)
        xs, ys = np.meshgrid(field.x[::step_x], field.y[::step_y])
        f = field.force[::step_y, ::step_x]
        magnitude = np.hypot(f[..., 0], f[..., 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            u, v = f[..., 0] / magnitude, f[..., 1] / magnitude
            shade = np.log10(magnitude)
        keep = np.isfinite(u) & np.isfinite(v) & np.isfinite(shade)
        quiver = ax.quiver(xs[keep], ys[keep], u[keep], v[keep], shade[keep], cmap="viridis",
                           angles="xy", scale_units="xy", scale=1.0 / (0.8 * _spacing(field)),
                           width=0.004, rasterized=True)
        fig.colorbar(quiver, ax=ax, label="log10 |grad U|")
    return fig


def contour_figure(layout: SceneLayout, field: FieldData,
                   critical: CriticalPoints | Unavailable) -> Figure:
    """Paper Fig. 2: filled contours of U, clipped where the repulsive poles blow up."""
    with _map_of_u(layout, field.goal, critical, f"U, goal = {field.goal_label}") as (fig, ax):
        shown, cap = _clipped(field.U)
        filled = ax.contourf(field.x, field.y, shown, levels=24, cmap="magma")
        filled.set_rasterized(True)
        ax.contour(field.x, field.y, shown, levels=12, colors="white", linewidths=0.4,
                   alpha=0.6)
        fig.colorbar(filled, ax=ax, label=f"U (clipped at {cap:.3g})")
    return fig


def surface_figure(field: FieldData, critical: CriticalPoints | Unavailable) -> Figure:
    """Paper Fig. 3: U as a 3-D surface (coarser grid, clipped like the contour plot)."""
    with fixed_style():
        fig = Figure(figsize=(6.0, 4.8))
        ax = fig.add_subplot(projection="3d")
        step_x = max(1, field.x.size // _SURFACE_POINTS)
        step_y = max(1, field.y.size // _SURFACE_POINTS)
        shown, cap = _clipped(field.U)
        xs, ys = np.meshgrid(field.x[::step_x], field.y[::step_y])
        zs = shown[::step_y, ::step_x]
        ax.plot_surface(xs, ys, np.ma.masked_invalid(zs), cmap="magma", linewidth=0,
                        antialiased=False, rcount=zs.shape[0], ccount=zs.shape[1],
                        rasterized=True)
        if isinstance(critical, CriticalPoints):
            for cp in critical.points:
                marker, color = MARKERS[cp.type]
                z = _value_near(field, cp.point)
                if z is not None:
                    ax.scatter([cp.point[0]], [cp.point[1]], [min(z, cap)], marker=marker,
                               s=40, depthshade=False, edgecolors="black",
                               c=color if cp.certified else "none")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_zlabel("U")
        ax.view_init(elev=35, azim=-60)
        ax.set_title(f"U surface, goal = {field.goal_label}")
    return fig


def basins_figure(layout: SceneLayout, basins: BasinData,
                  critical: CriticalPoints | Unavailable) -> Figure:
    """Basins of attraction: one colour per label, unlabelled starts left white."""
    title = "basins of attraction"
    if basins.fraction_to_goal is not None:
        title += f": {basins.fraction_to_goal:.1%} of starts reach the goal"
    with _map_of_u(layout, basins.goal, critical, title) as (fig, ax):
        labels = np.ma.masked_less(basins.labels, 0)
        n_labels = int(labels.max()) + 1 if labels.count() else 1
        palette = ListedColormap([_ROBOT_COLORS[i % len(_ROBOT_COLORS)]
                                  for i in range(n_labels)])
        dx = (basins.x[-1] - basins.x[0]) / max(basins.x.size - 1, 1) / 2
        dy = (basins.y[-1] - basins.y[0]) / max(basins.y.size - 1, 1) / 2
        ax.imshow(labels, origin="lower", cmap=palette, vmin=-0.5, vmax=n_labels - 0.5,
                  extent=(basins.x[0] - dx, basins.x[-1] + dx, basins.y[0] - dy,
                          basins.y[-1] + dy), interpolation="nearest", alpha=0.75,
                  rasterized=True)
    return fig


# -- simulated runs ---------------------------------------------------------------------


def trajectories_figure(layout: SceneLayout, sim: SimData, *,
                        highlight: Sequence[int] = (), upto: int | None = None,
                        title: str = "robot trajectories") -> Figure:
    """Paper Fig. 4: each robot's path, start (square) to end (circle)."""
    with fixed_style():
        fig = Figure(figsize=(5.6, 5.0))
        ax = fig.add_subplot()
        _draw_scene(ax, layout, goal=None)
        positions = sim.positions if upto is None else sim.positions[: upto + 1]
        for i in range(positions.shape[1]):
            color = _ROBOT_COLORS[i % len(_ROBOT_COLORS)]
            path = positions[:, i, :]
            ax.plot(path[:, 0], path[:, 1], color=color, linewidth=1.0, label=f"robot {i + 1}")
            ax.plot(*path[0], marker="s", color=color, markersize=4)
            ax.plot(*path[-1], marker="o", color=color, markersize=5,
                    markeredgecolor="black")
            if i in highlight:
                ax.add_patch(Circle(tuple(path[-1]), 0.06, fill=False, edgecolor="red",
                                    linewidth=1.5))
        ax.legend(loc="upper right", fontsize=6, framealpha=0.8)
        ax.set_title(title)
        _finish_map(ax, layout)
    return fig


def battery_fire_figure(sim: SimData) -> Figure:
    """Battery of each robot and intensity of each fire over time, with their thresholds."""
    with fixed_style():
        fig = Figure(figsize=(6.4, 4.6))
        top, bottom = fig.subplots(2, 1, sharex=True)
        t = np.arange(sim.battery.shape[0]) * sim.dt
        for i in range(sim.battery.shape[1]):
            top.plot(t, sim.battery[:, i], color=_ROBOT_COLORS[i % len(_ROBOT_COLORS)],
                     linewidth=1.0, label=f"robot {i + 1}")
        top.axhline(sim.low_threshold, color="black", linestyle="--", linewidth=0.8,
                    label="low threshold")
        top.set_ylabel("battery (%)")
        top.legend(loc="lower left", fontsize=6, ncol=3, framealpha=0.8)
        for k in range(sim.fire_intensity.shape[1]):
            bottom.plot(t, sim.fire_intensity[:, k], linewidth=1.2, label=f"fire {k + 1}")
        bottom.axhline(sim.fire_threshold, color="black", linestyle="--", linewidth=0.8,
                       label="out threshold")
        bottom.set_ylabel("fire intensity")
        bottom.set_xlabel(_time_label(sim))
        bottom.legend(loc="upper right", fontsize=6, framealpha=0.8)
        top.set_title("battery and fire intensity over time")
    return fig


def barrier_figure(sim: SimData) -> Figure:
    """The smallest barrier value over all robots and constraints at each step."""
    if sim.min_barrier is None:
        raise ValueError("barrier_figure needs sim.min_barrier; data.sim_data says when absent")
    with fixed_style():
        fig = Figure(figsize=(6.4, 3.2))
        ax = fig.add_subplot()
        t = np.arange(sim.min_barrier.shape[0]) * sim.dt
        ax.plot(t, sim.min_barrier, color="#2166ac", linewidth=1.0, label="min h")
        ax.axhline(0.0, color="#d73027", linewidth=0.8, label="h = 0 (unsafe below)")
        below = sim.min_barrier < 0
        if below.any():
            ax.fill_between(t, sim.min_barrier, 0.0, where=below, color="#d73027", alpha=0.3)
        ax.set_xlabel(_time_label(sim))
        ax.set_ylabel("minimum barrier value")
        ax.legend(loc="upper right", fontsize=6)
        ax.set_title("minimum barrier value over time")
    return fig


def counterexample_figure(cx: Counterexample) -> Figure:
    """A shrunk counterexample replayed up to its step, the robots it names circled red."""
    if isinstance(cx.sim, Unavailable) or isinstance(cx.layout, Unavailable):
        raise ValueError("counterexample_figure needs a replayed counterexample")
    label = " (corrected statement)" if cx.corrected else ""
    robots = ", ".join(str(r + 1) for r in cx.robots) or "none named"
    return trajectories_figure(
        cx.layout, cx.sim, highlight=cx.robots, upto=min(cx.step, cx.sim.positions.shape[0] - 1),
        title=f"counterexample{label} at step {cx.step}, robots {robots}",
    )


# -- helpers ------------------------------------------------------------------------------


def _draw_scene(ax, layout: SceneLayout, *, goal: tuple[float, float] | None) -> None:
    xmin, xmax, ymin, ymax = layout.bounds
    ax.add_patch(Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False,
                           edgecolor="black", linewidth=0.8))
    for x, y, rho0 in layout.influence:
        ax.add_patch(Circle((x, y), rho0, fill=False, edgecolor="#4d4d4d", linestyle=":",
                            linewidth=0.6))
    for x, y, r in layout.trees:
        ax.add_patch(Circle((x, y), r, color="#1b7837", zorder=3))
    for x, y, r in layout.fires:
        ax.add_patch(Circle((x, y), r, color="#fdae61", alpha=0.35, zorder=2))
        ax.plot(x, y, marker="*", color="#d73027", markersize=9, zorder=4)
    dx, dy, dr = layout.dock
    ax.add_patch(Rectangle((dx - dr, dy - dr), 2 * dr, 2 * dr, color="#4393c3", alpha=0.6,
                           zorder=2))
    if goal is not None:
        ax.plot(*goal, marker="P", color="black", markersize=8, zorder=5)


def _draw_critical(ax, critical: CriticalPoints | Unavailable) -> None:
    if not isinstance(critical, CriticalPoints):
        return
    seen = set()
    for cp in critical.points:
        marker, color = MARKERS[cp.type]
        key = (cp.type, cp.certified)
        label = None
        if key not in seen:
            seen.add(key)
            label = cp.type if cp.certified else f"{cp.type} (not certified)"
        ax.scatter([cp.point[0]], [cp.point[1]], marker=marker, s=60, zorder=6,
                   c=color if cp.certified else "none",
                   edgecolors="black" if cp.certified else color, linewidths=1.2, label=label)
    if seen:
        ax.legend(loc="lower left", fontsize=6, framealpha=0.8)


def _finish_map(ax, layout: SceneLayout) -> None:
    xmin, xmax, ymin, ymax = layout.bounds
    pad = 0.03 * max(xmax - xmin, ymax - ymin)
    ax.set_xlim(xmin - pad, xmax + pad)
    ax.set_ylim(ymin - pad, ymax + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")


def _clipped(U: np.ndarray) -> tuple[np.ndarray, float]:
    """U with the poles cut off at its 95th percentile, so the basin structure stays visible."""
    finite = U[np.isfinite(U)]
    cap = float(np.percentile(finite, 95)) if finite.size else 1.0
    return np.where(np.isfinite(U), np.minimum(U, cap), np.nan), cap


def _spacing(field: FieldData) -> float:
    step_x = max(1, field.x.size // _QUIVER_ARROWS)
    return float(abs(field.x[1] - field.x[0]) * step_x)


def _value_near(field: FieldData, point: tuple[float, float]) -> float | None:
    i = int(np.abs(field.x - point[0]).argmin())
    j = int(np.abs(field.y - point[1]).argmin())
    value = field.U[j, i]
    return float(value) if np.isfinite(value) else None


def _time_label(sim: SimData) -> str:
    return "step" if sim.dt == 1.0 else f"time (dt = {sim.dt:g})"
