"""Figures of simulation results (matplotlib), kept apart from the computation.

Only reads a :class:`~apfcheck.sim.result.SimResult`; never simulates.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from apfcheck.errors import InvalidArgument

__all__ = ["plot_barrier", "plot_trajectories"]


def plot_trajectories(result, path: str | Path | None = None, *, ax=None):
    """Draw robot trajectories, trees, fires and the dock; save to ``path`` when given.

    Returns the matplotlib Figure.

    Raises
    ------
    InvalidArgument
        If the result holds no traces (simulate with ``record=True``).
    """
    if not result.recorded:
        raise InvalidArgument("result has no traces; simulate with record=True to plot")
    import matplotlib

    if path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    s = result.scenario
    fig = ax.figure if ax is not None else plt.figure(figsize=(6, 6))
    ax = ax if ax is not None else fig.add_subplot(1, 1, 1)
    for t in s.trees:
        ax.add_patch(Circle(t.center, t.radius, color="darkgreen", alpha=0.8))
    for k, f in enumerate(s.fires):
        ax.add_patch(Circle(f.center, f.radius, color="orangered", alpha=0.25))
        ax.annotate(f"fire {k + 1}", f.center, ha="center", fontsize=8)
    ax.add_patch(Circle(s.dock.center, s.dock.radius, color="royalblue", alpha=0.3))
    pos = result.positions
    for i in range(pos.shape[1]):
        line, = ax.plot(pos[:, i, 0], pos[:, i, 1], lw=0.8, label=f"robot {i + 1}")
        ax.plot(*pos[0, i], "o", color=line.get_color(), ms=4)
        ax.plot(*pos[-1, i], "s", color=line.get_color(), ms=4)
    xmin, xmax, ymin, ymax = s.arena.bounds
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title(f"{s.name}: {result.steps_run} steps")
    if path is not None:
        fig.savefig(path)
        plt.close(fig)
    return fig


def plot_barrier(result, path: str | Path | None = None):
    """Plot ``min_barrier`` over time (the report's "minimum barrier value over time")."""
    import matplotlib

    if path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3))
    h = np.where(np.isfinite(result.min_barrier), result.min_barrier, np.nan)
    ax.plot(np.arange(h.size) * result.dt, h, lw=0.8)
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("time")
    ax.set_ylabel("min_ij ||p_i - p_j||^2 - (2r)^2")
    if path is not None:
        fig.savefig(path)
        plt.close(fig)
    return fig
