"""The data of the report's "where it holds" section: a sweep's points and a paving's boxes.

:func:`phase_data` turns sweep rows and paving boxes into plain cells and rectangles, with the
certified region in words; the report draws them (:mod:`apfcheck.report.where`) and shows them
in its Markdown and HTML. The base scenario's own point (the paper's parameters) is kept apart,
for the drawing to mark.

Sweep folders and paving files are data from disk, so the loaders trust none of it: each file
is read only when it is a regular file inside the folder given, and passes the checks of
:mod:`apfcheck.sweep.schema` (statuses in the verdict set, finite numbers, the right types)
before anything is drawn.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from apfcheck.errors import InvalidArgument
from apfcheck.sweep.limits import MAX_WHERE_FILE_BYTES
from apfcheck.sweep.schema import check_manifest, check_paving, check_rows, loads_strict

__all__ = ["PhaseData", "format_number", "load_paving", "load_sweep", "load_where",
           "phase_data"]


@dataclass(frozen=True)
class PhaseData:
    """What the diagram shows: axis names and ranges, point cells, paving boxes, the base point."""

    title: str
    x: str
    y: str | None
    xrange: tuple[float, float]
    yrange: tuple[float, float]
    points: tuple[tuple[float, float, str], ...]
    boxes: tuple[tuple[float, float, float, float, str], ...]
    base: tuple[float, float] | None
    words: str


def _short(path: str) -> str:
    return path.rsplit(".", 1)[-1]


def phase_data(*, rows: Sequence[Mapping[str, Any]] = (), manifest: Mapping[str, Any] | None = None,
               column: str | None = None, paving: Mapping[str, Any] | None = None,
               title: str = "") -> PhaseData:
    """Cells from a sweep's rows (status in ``column``) and boxes from a paving JSON dict.

    Examples
    --------
    >>> rows = [{"potential.k_rep": 0.1, "thm1.convergence.status": "PROVED"},
    ...         {"potential.k_rep": 0.3, "thm1.convergence.status": "REFUTED"}]
    >>> man = {"params": [{"path": "potential.k_rep", "lo": 0.1, "hi": 0.3, "base": 0.3}]}
    >>> d = phase_data(rows=rows, manifest=man, column="thm1.convergence.status")
    >>> d.points, d.base
    (((0.1, 0.0, 'PROVED'), (0.3, 0.0, 'REFUTED')), (0.3, 0.0))
    """
    xs: list[str] = []
    ranges: dict[str, tuple[float, float]] = {}
    base: dict[str, float] = {}
    if manifest:
        for p in manifest["params"][:2]:
            name = _short(p["path"])
            xs.append(name)
            ranges[name] = (float(p["lo"]), float(p["hi"]))
            if p.get("base") is not None:
                base[name] = float(p["base"])
    if paving:
        for k, (lo, hi) in paving["domain"].items():
            if k not in xs:
                xs.append(k)
            a, b = ranges.get(k, (lo, hi))
            ranges[k] = (min(a, lo), max(b, hi))
        for k, v in (paving.get("base") or {}).items():
            base.setdefault(k, float(v))
    if not xs:
        raise ValueError("phase_data: give a sweep (rows and manifest) or a paving")
    x, y = xs[0], (xs[1] if len(xs) > 1 else None)
    points = []
    if rows and manifest and column:
        paths = [p["path"] for p in manifest["params"][:2]]
        for r in rows:
            status = r.get(column)
            if isinstance(status, int | float) and not isinstance(status, bool):
                # A numeric column (a measure, a claim's evidence value) shows its sign.
                status = "NONNEGATIVE" if status >= 0 else "NEGATIVE"
            status = status or ("INVALID" if not r.get("valid", True) else "ERROR")
            py = float(r[paths[1]]) if len(paths) > 1 else 0.0
            points.append((float(r[paths[0]]), py, str(status)))
    boxes = []
    for b in (paving or {}).get("boxes", ()):
        bx = b["bounds"][x]
        by = b["bounds"][y] if y else (0.0, 1.0)
        boxes.append((bx[0], bx[1], by[0], by[1], b["status"]))
    words = _words(paving, x, y) if paving else _point_words(points, column or "")
    yr = ranges[y] if y else (0.0, 1.0)
    b = (base[x], base[y] if y else 0.0) if x in base and (y is None or y in base) else None
    return PhaseData(title, x, y, ranges[x], yr, tuple(points), tuple(boxes), b, words)


def format_number(v: float) -> str:
    """``v`` as the section writes a parameter value: four significant digits.

    Examples
    --------
    >>> format_number(0.123456), format_number(2.0)
    ('0.1235', '2')
    """
    return f"{v:.4g}"


def _words(paving: Mapping[str, Any], x: str, y: str | None) -> str:
    fr = paving.get("fractions", {})
    proved = [b for b in paving["boxes"] if b["status"] == "proved"]
    refuted = [b for b in paving["boxes"] if b["status"] == "refuted"]
    goals = ", ".join(paving.get("goals", ()))
    dom = " x ".join(f"{k} in [{format_number(lo)}, {format_number(hi)}]" for k, (lo, hi) in
                     paving["domain"].items())
    parts = [f"Over {dom} (goals {goals}), depth {paving['depth']}: "
             f"{fr.get('proved', 0):.0%} of the parameter area is certified "
             f"({paving.get('property', '')}, for every parameter in each box), "
             f"{fr.get('refuted', 0):.0%} refuted (a certified false minimum at the box "
             f"centre), {fr.get('undecided', 0):.0%} undecided."]
    if proved:
        for k in (x, y):
            if k is None:
                continue
            lo = min(b["bounds"][k][0] for b in proved)
            hi = max(b["bounds"][k][1] for b in proved)
            parts.append(f"Certified boxes span {k} in [{format_number(lo)}, {format_number(hi)}].")
    if refuted:
        parts.append(f"Example refutation: {refuted[0]['detail']} at "
                     + ", ".join(f"{k} = {format_number(v)}" for k, v in
                                 refuted[0]["witness_params"].items()) + ".")
    return " ".join(parts)


def _point_words(points, column: str) -> str:
    counts: dict[str, int] = {}
    for *_, s in points:
        counts[s] = counts.get(s, 0) + 1
    what = ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
    if set(counts) <= {"NONNEGATIVE", "NEGATIVE", "INVALID", "ERROR"}:
        return (f"{len(points)} sampled points of {column}: {what} (the sign of a measured "
                "value at points, not a verdict and not a region).")
    return f"{len(points)} sampled points of {column}: {what} (verdicts at points, not a region)."


# -- loading what a sweep or a region wrote ------------------------------------------------

#: The table names ``apfcheck sweep`` writes (``sweep.json`` names one of them).
TABLE_NAMES = ("sweep.parquet", "sweep.jsonl")


def _shown(path: Path | str) -> str:
    return repr(str(path))


def _why(exc: BaseException) -> str:
    """An exception as one short line (pyarrow's messages span several)."""
    return " ".join(f"{type(exc).__name__}: {exc}".split())[:300]


def _regular_file(path: Path, what: str, *, limit: int | None) -> None:
    """Refuse anything but a regular file of at most ``limit`` bytes (a FIFO would block)."""
    try:
        st = os.stat(path)
    except OSError as exc:
        raise InvalidArgument(f"{what}: cannot read {_shown(path)}: {exc.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise InvalidArgument(f"{what}: not a regular file: {_shown(path)}")
    if limit is not None and st.st_size > limit:
        raise InvalidArgument(f"{what}: {_shown(path)} is {st.st_size} bytes, over the limit "
                              f"of {limit} (MAX_WHERE_FILE_BYTES)")


def _read_json(path: Path, what: str) -> object:
    _regular_file(path, what, limit=MAX_WHERE_FILE_BYTES)
    try:
        with open(path, "rb") as fh:
            return loads_strict(fh.read(MAX_WHERE_FILE_BYTES + 1).decode("utf-8"))
    except RecursionError:
        raise InvalidArgument(f"{what}: {_shown(path)} is nested too deeply") from None
    except (OSError, ValueError) as exc:  # UnicodeDecodeError and JSONDecodeError included
        raise InvalidArgument(f"{what}: cannot read {_shown(path)}: {_why(exc)}") from None


def _inside(folder: Path, name: str, what: str) -> Path:
    """``folder / name``, refused unless it stays inside ``folder`` (no ``..``, no absolute
    path, no symlink out of it)."""
    if name not in TABLE_NAMES:
        raise InvalidArgument(f"{what}: table: expected one of {', '.join(TABLE_NAMES)} "
                              f"(a file of the sweep folder), got {name!r:.80}")
    path = folder / name
    root = folder.resolve()
    if not path.resolve().is_relative_to(root):
        raise InvalidArgument(f"{what}: table {name!r} leads outside the sweep folder "
                              f"(a symlink to {str(path.resolve())!r})")
    return path


def _read_rows(path: Path, what: str) -> list:
    """The rows of a sweep table, refused when unreadable or with more rows than a sweep has."""
    from apfcheck.sweep.limits import MAX_POINTS

    if path.suffix == ".parquet":
        _regular_file(path, what, limit=MAX_WHERE_FILE_BYTES)
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise InvalidArgument(f"{what}: reading {_shown(path)} needs pyarrow") from None
        try:
            pf = pq.ParquetFile(path)
            if pf.metadata.num_rows > MAX_POINTS:
                raise InvalidArgument(f"{what}: table has {pf.metadata.num_rows} rows, more "
                                      f"than a sweep has ({MAX_POINTS}, MAX_POINTS)")
            return pf.read().to_pylist()
        except (pa.ArrowException, OSError, ValueError, TypeError, KeyError, IndexError,
                NotImplementedError, OverflowError) as exc:
            raise InvalidArgument(f"{what}: cannot read {_shown(path)}: {_why(exc)}") from None
    _regular_file(path, what, limit=MAX_WHERE_FILE_BYTES)
    try:
        lines = [line for line in path.read_bytes().decode("utf-8").splitlines()
                 if line.strip()]
        if len(lines) > MAX_POINTS:
            raise InvalidArgument(f"{what}: table has {len(lines)} rows, more than a sweep "
                                  f"has ({MAX_POINTS}, MAX_POINTS)")
        return [loads_strict(line) for line in lines]
    except RecursionError:
        raise InvalidArgument(f"{what}: {_shown(path)} is nested too deeply") from None
    except (OSError, ValueError) as exc:
        raise InvalidArgument(f"{what}: cannot read {_shown(path)}: {_why(exc)}") from None


def load_sweep(folder: Path | str, *, column: str | None = None) -> PhaseData:
    """The diagram of an ``apfcheck sweep`` output folder (its ``sweep.json`` and table).

    ``column`` defaults to the first ``*.status`` (or ``equilibria.no_false_minimum``) column.
    Only the table that ``sweep.json`` names, ``sweep.parquet`` or ``sweep.jsonl`` in the same
    folder, is read; the manifest and the rows pass
    :func:`~apfcheck.sweep.schema.check_manifest` and :func:`~apfcheck.sweep.schema.check_rows`.

    Raises
    ------
    InvalidArgument
        No ``sweep.json`` in ``folder``; a table outside the folder; a status outside the
        verdict set, a swept value that is not a finite number, or another malformed field;
        ``column`` is not a status column of the table.
    """
    folder = Path(folder)
    what = f"sweep {_shown(folder)}"
    man_path = folder / "sweep.json"
    if not man_path.is_file():
        raise InvalidArgument(f"sweep: no sweep.json in {_shown(folder)}")
    if not man_path.resolve().is_relative_to(folder.resolve()):
        raise InvalidArgument(f"{what}: sweep.json leads outside the sweep folder")
    man = _read_json(man_path, what)
    check_manifest(man, what)
    rows = _read_rows(_inside(folder, man["table"], what), what)
    col = column
    if col is None:
        cands = [c for c in (rows[0] if rows and isinstance(rows[0], dict) else {})
                 if isinstance(c, str) and (c.endswith(".status")
                                            or c == "equilibria.no_false_minimum")]
        col = cands[0] if cands else None
    if col is None or (rows and isinstance(rows[0], dict) and col not in rows[0]):
        raise InvalidArgument(f"column: {col!r} is not a status column of {_shown(folder)}")
    check_rows(rows, man, col, what)
    return phase_data(rows=rows, manifest=man, column=col,
                      title=f"{col} over the sweep of {man['base_scenario']}")


def load_paving(path: Path | str) -> PhaseData:
    """The diagram of an ``apfcheck region`` output (a paving JSON file).

    The document passes :func:`~apfcheck.sweep.schema.check_paving` first.

    Raises
    ------
    InvalidArgument
        The file cannot be read, is not an ``apfcheck.paving`` document, or holds a status
        outside ``proved``/``refuted``/``undecided``, a number that is not finite, or another
        malformed field.
    """
    path = Path(path)
    what = f"paving {_shown(path)}"
    pv = _read_json(path, what)
    if not isinstance(pv, dict) or pv.get("kind") != "apfcheck.paving":
        raise InvalidArgument(f"paving: {_shown(path)} is not an apfcheck region output")
    check_paving(pv, what)
    return phase_data(paving=pv, title=f"certified region of {pv['scenario']}"
                      f" over ({', '.join(pv['params'])}), goals {', '.join(pv['goals'])}")


def _is_paving(path: Path) -> bool:
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            return False
        with open(path, encoding="utf-8") as fh:
            return '"apfcheck.paving"' in fh.read(4096)
    except (OSError, UnicodeDecodeError):
        return False


def load_where(path: Path | str) -> list[PhaseData]:
    """Every diagram under ``path``: a sweep folder and/or the pavings (``*.json``) in it.

    ``path`` may also be a paving file itself.  Files are taken in name order, so the same
    folder always gives the same section. A paving in the folder that is a symlink out of it
    is refused, as the sweep's table is.

    Raises
    ------
    InvalidArgument
        ``where: ...`` if ``path`` holds neither a sweep nor a paving, or what it holds is
        refused by :func:`load_sweep` or :func:`load_paving`.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     load_where(d)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: where: ... holds no sweep.json and no apfcheck region output
    """
    path = Path(path)
    if path.is_file():
        return [load_paving(path)]
    if not path.is_dir():
        raise InvalidArgument(f"where: no such folder or file {_shown(path)}")
    items = []
    if (path / "sweep.json").is_file():
        items.append(load_sweep(path))
    root = path.resolve()
    for f in sorted(path.glob("*.json")):
        if f.name != "sweep.json" and f.is_file() and _is_paving(f):
            if not f.resolve().is_relative_to(root):
                raise InvalidArgument(f"where: {_shown(f)} leads outside {_shown(path)} "
                                      f"(a symlink to {str(f.resolve())!r})")
            items.append(load_paving(f))
    if not items:
        raise InvalidArgument(f"where: {_shown(path)} holds no sweep.json and no apfcheck "
                              "region output")
    return items
