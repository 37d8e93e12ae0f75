"""Recorded trajectories: read poses per step from a file and score them with a scenario's rules.

A recorded run (a log of a real robot run, of the published script, or of any simulator) is a
sequence of poses, one row per step.  :func:`read_trajectory` reads it from npz, CSV or Parquet
(formats in docs/monitor.md); :func:`score_trajectory` replays it through the simulator's own
kernels with the motion taken from the file instead of integrated: the kernels keep the books
exactly as in a simulation (targets and modes, battery decay, low-battery crossings, the dock,
the fires and the freeze under the scenario's ``fire.*``, ``energy.*`` and ``sim.zone_test``
rules, the collision, overlap, tree and boundary checks), so the result is a
:class:`~apfcheck.sim.result.SimResult` that :mod:`apfcheck.sim.monitors` scores unchanged.
This module reads files and hands arrays to :mod:`apfcheck.sim.loop`; it restates no rule.
"""

from __future__ import annotations

import csv
import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from apfcheck.errors import InvalidArgument, InvalidTrace
from apfcheck.scenario import Scenario, limits

__all__ = ["CSV_COLUMNS", "TRACE_FORMATS", "Trajectory", "read_trajectory", "score_trajectory"]

#: File suffixes read, and the format each one names.
TRACE_FORMATS = {".npz": "npz", ".csv": "csv", ".parquet": "parquet", ".pq": "parquet"}
#: Columns of the CSV and Parquet forms: one row per robot and step (``theta`` may be left out
#: for single-integrator scenarios).
CSV_COLUMNS = ("step", "robot", "x", "y", "theta")


@dataclass(frozen=True)
class Trajectory:
    """Recorded poses, one row per state.

    Parameters
    ----------
    poses
        Shape (S, N, 3): ``[x, y, theta]`` of each robot's centre (theta in radians; 0 where
        the file gives none) in state ``k``, the state the ``k``-th recorded step starts from.
        Row ``S - 1`` is the state after the last step, so the file holds ``S - 1`` steps.
    source
        Where it was read from (for messages), or ``"<array>"``.
    has_heading
        Whether the file gave headings.

    Examples
    --------
    >>> tr = Trajectory(np.zeros((3, 2, 3)))
    >>> tr.steps, tr.robots
    (2, 2)
    """

    poses: np.ndarray
    source: str = "<array>"
    has_heading: bool = True

    def __post_init__(self) -> None:
        poses = np.array(self.poses, dtype=float)
        if poses.ndim != 3 or poses.shape[2] != 3:
            raise InvalidTrace("poses", f"expected shape (states, robots, 3), got "
                               f"{tuple(poses.shape)}")
        if poses.shape[0] < 2 or poses.shape[1] < 1:
            raise InvalidTrace("poses", f"expected at least 2 states (one step) of at least "
                               f"one robot, got shape {tuple(poses.shape)}")
        _finite(poses, "poses")
        poses.setflags(write=False)
        object.__setattr__(self, "poses", poses)

    @property
    def steps(self) -> int:
        """Recorded steps (states minus one)."""
        return self.poses.shape[0] - 1

    @property
    def robots(self) -> int:
        """Robots per state."""
        return self.poses.shape[1]


def _finite(a: np.ndarray, name: str) -> None:
    bad = np.argwhere(~np.isfinite(a))
    if len(bad):
        where = ", ".join(str(int(i)) for i in bad[0])
        raise InvalidTrace(f"{name}[{where}]", f"expected a finite number, got "
                           f"{float(a[tuple(bad[0])])!r}")


def read_trajectory(path: str | Path) -> Trajectory:
    """Read a recorded trajectory from a ``.npz``, ``.csv`` or ``.parquet`` file.

    npz: an array ``poses`` of shape (S, 3, N) (the Robotarium's ``get_poses()`` layout,
    stacked: rows x, y, theta) or (S, 2, N) without headings, one entry per state; and
    optionally ``poses_post`` of the same shape, the poses after each step, when the log was
    written before and after every step (the trajectory is then ``poses`` followed by the last
    ``poses_post``, and ``poses_post[k]`` must equal ``poses[k + 1]``).  CSV and Parquet: one
    row per robot and state, columns ``step`` (consecutive integers), ``robot`` (0 to N - 1)
    and ``x``, ``y`` and optionally ``theta``; every (step, robot) pair exactly once, in any
    order.

    Raises
    ------
    InvalidTrace
        On a missing file, an unknown suffix, a missing or malformed array or column, or a
        value that is not finite; the message names the field.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "run.csv"
    >>> _ = f.write_text("step,robot,x,y,theta\\n0,0,0.1,0.2,0\\n1,0,0.1,0.3,0\\n")
    >>> read_trajectory(f).poses[:, 0, 1].tolist()
    [0.2, 0.3]
    """
    p = Path(path)
    # repr() quotes the path and shows any control character as an escape.
    shown = limits.shown_key(repr(str(path)))
    kind = TRACE_FORMATS.get(p.suffix.lower())
    if kind is None:
        raise InvalidTrace("trace", f"expected a {', '.join(sorted(TRACE_FORMATS))} file, got "
                           f"{shown}")
    if not p.exists():
        raise InvalidTrace("trace", f"no such file: {shown}")
    if not p.is_file():
        raise InvalidTrace("trace", f"not a regular file: {shown}")
    try:
        if kind == "npz":
            poses, heading = _read_npz(p)
        elif kind == "csv":
            poses, heading = _read_csv(p)
        else:
            poses, heading = _read_parquet(p)
    except OSError as exc:
        raise InvalidTrace("trace", f"cannot read {shown}: {exc.strerror or exc}") from None
    return Trajectory(poses, source=str(path), has_heading=heading)


def _read_npz(p: Path) -> tuple[np.ndarray, bool]:
    import zipfile

    if not zipfile.is_zipfile(p):
        # np.load would take anything else for a .npy array or a pickle.
        raise InvalidTrace("trace", "not an npz archive (the zip of named arrays "
                           "numpy.savez(file, poses=...) writes)")
    try:
        # No pickles: a trace is numbers, and loading a pickle runs code.
        with np.load(p, allow_pickle=False) as z:
            names = list(z.files)
            if "poses" not in names:
                raise InvalidTrace("poses", f"missing array (the file has: "
                                   f"{', '.join(names) or 'none'})")
            pre = _npz_array(z, "poses")
            post = _npz_array(z, "poses_post") if "poses_post" in names else None
    except (zipfile.BadZipFile, ValueError, EOFError) as exc:
        if isinstance(exc, InvalidTrace):
            raise
        if "pickle" in str(exc):
            raise InvalidTrace("trace", "holds pickled objects, which are never loaded (they "
                               "can run code); save plain numeric arrays") from None
        raise InvalidTrace("trace", f"not a readable npz file: {exc}") from None
    if post is not None:
        if post.shape != pre.shape:
            raise InvalidTrace("poses_post", f"expected the shape of poses {pre.shape}, got "
                               f"{post.shape}")
        _finite(post, "poses_post")
        _finite(pre, "poses")
        differ = np.flatnonzero(np.any(post[:-1] != pre[1:], axis=(1, 2)))
        if len(differ):
            k = int(differ[0])
            raise InvalidTrace(f"poses_post[{k}]", f"differs from poses[{k + 1}] (each step's "
                               "poses after must be the next step's poses before)")
        pre = np.concatenate([pre, post[-1:]])
    heading = pre.shape[1] == 3
    # (S, 3, N) or (S, 2, N) -> (S, N, 3)
    out = np.zeros((pre.shape[0], pre.shape[2], 3))
    out[:, :, : pre.shape[1]] = pre.transpose(0, 2, 1)
    return out, heading


def _npz_array(z, name: str) -> np.ndarray:
    a = z[name]
    if a.dtype.kind not in "iuf":
        raise InvalidTrace(name, f"expected numbers, got dtype {a.dtype}")
    if a.ndim != 3 or a.shape[1] not in (2, 3) or a.shape[2] < 1:
        raise InvalidTrace(name, f"expected shape (states, 3, robots) (rows x, y, theta) or "
                           f"(states, 2, robots), got {tuple(a.shape)}")
    if a.shape[0] > limits.MAX_STEPS + 1:
        raise InvalidTrace(name, f"{a.shape[0]} states, over the limit of "
                           f"{limits.MAX_STEPS + 1} (MAX_STEPS + 1)")
    return a.astype(float)


def _read_csv(p: Path) -> tuple[np.ndarray, bool]:
    with p.open(newline="", encoding="utf-8-sig") as fh:
        reader = csv.reader(fh)
        try:
            header = next(reader)
        except StopIteration:
            raise InvalidTrace("trace", "empty CSV file, expected a header row "
                               f"{','.join(CSV_COLUMNS)}") from None
        except (csv.Error, UnicodeDecodeError) as exc:
            raise InvalidTrace("trace", f"not a readable CSV file: {exc}") from None
        names = [h.strip() for h in header]
        index = _columns(names)
        cols: dict[str, list[float]] = {c: [] for c in index}
        try:
            for line, row in enumerate(reader, start=2):
                if not row or all(not cell.strip() for cell in row):
                    continue
                if len(row) != len(names):
                    raise InvalidTrace(f"line {line}", f"expected {len(names)} fields "
                                       f"({','.join(names)}), got {len(row)}")
                for c, k in index.items():
                    cols[c].append(_cell(row[k], c, line))
                if len(cols["step"]) > limits.MAX_STEPS * limits.MAX_ROBOTS:
                    raise InvalidTrace("trace", "more rows than MAX_STEPS x MAX_ROBOTS")
        except (csv.Error, UnicodeDecodeError) as exc:
            raise InvalidTrace("trace", f"not a readable CSV file: {exc}") from None
    return _long_to_poses({c: np.asarray(v, dtype=float) for c, v in cols.items()},
                          "line", first_row=2)


def _cell(text: str, column: str, line: int) -> float:
    try:
        return float(text)
    except ValueError:
        raise InvalidTrace(f"{column} (line {line})", f"expected a number, got "
                           f"{limits.shown_key(text)!r}") from None


def _columns(names: list[str]) -> dict[str, int]:
    index = {}
    for c in CSV_COLUMNS:
        if c in names:
            index[c] = names.index(c)
        elif c != "theta":
            raise InvalidTrace(c, f"missing column (the file has: "
                               f"{', '.join(limits.shown_key(n) for n in names) or 'none'}; "
                               f"expected {', '.join(CSV_COLUMNS)})")
    return index


def _read_parquet(p: Path) -> tuple[np.ndarray, bool]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(p)
    except (pa.ArrowException, ValueError) as exc:
        raise InvalidTrace("trace", f"not a readable Parquet file: {exc}") from None
    index = _columns(list(table.column_names))
    cols = {}
    for c in index:
        col = table.column(c)
        if not (pa.types.is_integer(col.type) or pa.types.is_floating(col.type)):
            raise InvalidTrace(c, f"expected a numeric column, got type {col.type}")
        if col.null_count:
            raise InvalidTrace(c, f"{col.null_count} missing values")
        cols[c] = col.to_numpy().astype(float)
    return _long_to_poses(cols, "row", first_row=0)


def _long_to_poses(cols: dict[str, np.ndarray], unit: str, *, first_row: int
                   ) -> tuple[np.ndarray, bool]:
    """(S, N, 3) poses from long-form columns (one entry per robot and state)."""
    for c, v in cols.items():
        bad = np.flatnonzero(~np.isfinite(v))
        if len(bad):
            raise InvalidTrace(f"{c} ({unit} {int(bad[0]) + first_row})",
                               f"expected a finite number, got {float(v[bad[0]])!r}")
    step, robot = cols["step"], cols["robot"]
    if len(step) == 0:
        raise InvalidTrace("trace", "no data rows")
    for name, v in (("step", step), ("robot", robot)):
        frac = np.flatnonzero(v != np.round(v))
        if len(frac):
            raise InvalidTrace(f"{name} ({unit} {int(frac[0]) + first_row})",
                               f"expected an integer, got {float(v[frac[0]])!r}")
    if robot.min() < 0:
        k = int(np.argmin(robot))
        raise InvalidTrace(f"robot ({unit} {k + first_row})",
                           f"expected a robot index >= 0, got {int(robot[k])}")
    n = int(robot.max()) + 1
    s0 = int(step.min())
    states = int(step.max()) - s0 + 1
    if states > limits.MAX_STEPS + 1:
        raise InvalidTrace("step", f"{states} states, over the limit of "
                           f"{limits.MAX_STEPS + 1} (MAX_STEPS + 1)")
    if n > limits.MAX_ROBOTS:
        raise InvalidTrace("robot", f"{n} robots, over the limit of {limits.MAX_ROBOTS} "
                           "(MAX_ROBOTS)")
    cell = (step.astype(np.int64) - s0) * n + robot.astype(np.int64)
    seen = np.zeros(states * n, dtype=np.int64)
    np.add.at(seen, cell, 1)
    twice = np.flatnonzero(seen > 1)
    if len(twice):
        k = int(twice[0])
        raise InvalidTrace("step", f"step {k // n + s0} lists robot {k % n} more than once")
    missing = np.flatnonzero(seen == 0)
    if len(missing):
        k = int(missing[0])
        raise InvalidTrace("step", f"step {k // n + s0} has no row for robot {k % n} (every "
                           f"step lists every robot 0..{n - 1} once, steps consecutive)")
    poses = np.zeros((states * n, 3))
    poses[cell, 0] = cols["x"]
    poses[cell, 1] = cols["y"]
    if "theta" in cols:
        poses[cell, 2] = cols["theta"]
    return poses.reshape(states, n, 3), "theta" in cols


def score_trajectory(scenario: Scenario, trajectory: Trajectory, *, startup_steps: int = 0,
                     record: bool = False):
    """Score a recorded trajectory with ``scenario``'s rules: a :class:`SimResult`.

    The poses come from ``trajectory``; everything else is the scenario's bookkeeping, run by
    the simulator's kernels: starting batteries and fire intensities, targets and modes under
    ``sim.allocation``, battery decay and costs, low-battery crossings, recharges at the dock,
    fire updates and the freeze (``fire.*``, ``energy.recharge_order``, ``sim.zone_test``), and
    the collision, overlap, tree and boundary checks.  Event steps are state indices of the
    trajectory: an event at step ``t`` happened during the step from state ``t - 1`` to ``t``.
    The first ``startup_steps`` steps are the scenario's start-up phase (no battery drawn,
    no fire burns down).  The whole trajectory is scored, even after every fire is out, and
    the scenario's controller is not consulted (no ``non_finite_force`` events).

    Parameters
    ----------
    scenario
        A validated scenario with ``robots.count`` robots.
    trajectory
        The recorded poses.
    startup_steps
        Recorded steps that belong to the start-up phase (default 0: the trajectory is the main
        loop).
    record
        Keep full traces (battery, intensity, modes) in the result.

    Raises
    ------
    InvalidTrace
        If the trajectory's robot count is not the scenario's, unicycle robots come without
        headings, or ``startup_steps`` leaves no main-loop step.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> still = np.zeros((11, 5, 3))  # five robots parked on a row for 10 steps
    >>> still[:, :, 0] = [-0.6, -0.3, 0.0, 0.3, 0.6]
    >>> r = score_trajectory(load_scenario("paper"), Trajectory(still))
    >>> r.steps_run, round(float(r.final_battery[0]), 9), r.fires_out_step
    (10, 94.75, (None, None, None))
    """
    from apfcheck.sim.loop import score_poses

    if not isinstance(scenario, Scenario):
        raise InvalidArgument(f"scenario must be a Scenario, got {type(scenario).__name__}")
    if not isinstance(trajectory, Trajectory):
        raise InvalidArgument(f"trajectory must be a Trajectory, got "
                              f"{type(trajectory).__name__}")
    if isinstance(startup_steps, bool) or not isinstance(startup_steps, int) or \
            startup_steps < 0:
        raise InvalidArgument(f"startup_steps must be an int >= 0, got "
                              f"startup_steps={startup_steps!r}")
    n = scenario.robots.count
    if trajectory.robots != n:
        raise InvalidTrace("poses", f"{trajectory.robots} robots per state, but the scenario "
                           f"has robots.count = {n}")
    if scenario.robots.dynamics == "unicycle" and not trajectory.has_heading:
        raise InvalidTrace("theta", "missing: robots.dynamics is 'unicycle', so the control "
                           "points need each robot's heading")
    if startup_steps >= trajectory.steps:
        raise InvalidTrace("startup_steps", f"expected fewer than the {trajectory.steps} "
                           f"recorded steps, got {startup_steps}")
    sim = dataclasses.replace(scenario.sim, steps=trajectory.steps - startup_steps,
                              startup_steps=startup_steps, stop_when_fires_out=False,
                              engine="apfcheck", filter="none")
    return score_poses(dataclasses.replace(scenario, sim=sim), trajectory.poses, record=record)
