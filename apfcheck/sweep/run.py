"""The sweep driver: points to Dask tasks, a content-addressed cache, an incremental table.

Layout of the output folder ``DIR``::

    DIR/sweep.json           what was swept (params, sample, items, profile, counts)
    DIR/sweep.parquet        one row per finished point (sweep.jsonl without pyarrow)
    DIR/cache/<sha256>.json  one item (claim or measure) of one point

A cache key is the SHA-256 of the apfcheck version, the settings profile, the item and the
point's scenario TOML, so ``--resume`` (or any later sweep that meets the same point) re-runs
only what is missing, and a new apfcheck version never reuses old results. The table is
rewritten atomically (temporary file, then ``os.replace``) as points finish, so an interrupted
sweep leaves a valid table of the points done so far. Tasks go to a ``distributed.Client``;
this module never schedules anything itself.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import apfcheck
from apfcheck.errors import InvalidScenario
from apfcheck.fileio import write_atomic
from apfcheck.sweep.params import ParamRange, Sample, _lookup, point_scenario, swept_readings

__all__ = ["SweepResult", "cache_key", "read_table", "run_sweep", "table_path"]

#: ``progress(done, total)`` after each finished point (cached ones count at the start).
Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class SweepResult:
    """What a sweep did: its rows (in point order) and how many points it computed."""

    rows: tuple[Mapping[str, Any], ...]
    table: Path
    total: int
    computed: int
    cached: int
    invalid: int
    interrupted: bool = False
    manifest: Mapping[str, Any] = field(default_factory=dict)


def cache_key(toml_text: str, item: str, profile: str, *, version: str | None = None) -> str:
    """SHA-256 of (apfcheck version, profile, item, scenario TOML).

    Examples
    --------
    >>> a = cache_key('name = "x"\\n', "claim:thm1.convergence", "quick", version="1")
    >>> a == cache_key('name = "x"\\n', "claim:thm1.convergence", "quick", version="2")
    False
    """
    v = apfcheck.__version__ if version is None else version
    h = hashlib.sha256()
    for part in (v, profile, item, toml_text):
        h.update(part.encode("utf-8"))
        h.update(b"\0")
    return h.hexdigest()


def _atomic_write_bytes(target: Path, data: bytes) -> None:
    write_atomic(target, data)


def _have_pyarrow() -> bool:
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return False
    return True


def table_path(out: Path) -> Path:
    """The table file of a sweep in ``out``: Parquet with pyarrow, else JSON lines."""
    return out / ("sweep.parquet" if _have_pyarrow() else "sweep.jsonl")


def _write_table(path: Path, rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> None:
    full = [{c: row.get(c) for c in columns} for row in rows]
    if path.suffix == ".parquet":
        import io

        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pylist(full) if full else pa.table(
            {c: pa.array([], pa.null()) for c in columns})
        buf = io.BytesIO()
        pq.write_table(table, buf)
        _atomic_write_bytes(path, buf.getvalue())
    else:
        text = "".join(json.dumps(r, sort_keys=False) + "\n" for r in full)
        _atomic_write_bytes(path, text.encode("utf-8"))


def read_table(path: Path) -> list[dict[str, Any]]:
    """The rows of a sweep table (``.parquet`` or ``.jsonl``), in point order."""
    path = Path(path)
    if path.is_dir():
        path = next((p for p in (path / "sweep.parquet", path / "sweep.jsonl") if p.exists()),
                    path / "sweep.parquet")
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        return pq.read_table(path).to_pylist()
    return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line]


def _row(index: int, values: Mapping[str, Any], items: Sequence[str], results: Mapping[str, dict],
         scenario_hash: str | None, reason: str | None) -> dict[str, Any]:
    row: dict[str, Any] = {"point": index, **{k: values[k] for k in values}}
    row["valid"] = reason is None
    row["reason"] = reason
    duration = 0.0
    for item in items:
        kind, _, name = item.partition(":")
        rec = results.get(item, {})
        duration += float(rec.get("duration_s", 0.0) or 0.0)
        if kind == "claim":
            row[f"{name}.status"] = rec.get("status", "INVALID" if reason else None)
            row[f"{name}.robustness"] = rec.get("robustness", "not-assessed")
            row[f"{name}.message"] = rec.get("message", reason)
            for key, value in rec.items():  # corrected_status, evidence.* (key measures)
                if key == "corrected_status" or key.startswith("evidence."):
                    row[f"{name}.{key}"] = value
        else:
            for key, value in rec.items():
                if key != "duration_s":
                    row[f"{name}.{key}"] = value
    row["duration_s"] = round(duration, 6)
    row["scenario_sha256"] = scenario_hash
    row["apfcheck_version"] = apfcheck.__version__
    return row


def run_sweep(base_doc: Mapping[str, Any], ranges: Sequence[ParamRange],
              points: Sequence[Mapping[str, Any]], items: Sequence[str], out: Path, *,
              client, settings, resume: bool = False, sample: Sample | None = None,
              seed: int = 0, base_name: str = "", progress: Progress | None = None
              ) -> SweepResult:
    """Run every point's items on ``client`` and write the table and cache under ``out``.

    Parameters
    ----------
    base_doc
        The base scenario's TOML document (``points`` override its keys).
    ranges, points
        The swept keys and the points drawn from them (:func:`~apfcheck.sweep.sample_points`).
    items
        ``claim:ID`` and ``measure:NAME`` entries; every point runs all of them.
    out
        Output folder (created).
    client
        A ``distributed.Client``; each point needing work is one task.
    settings
        Budget profile passed to every claim and measure.
    resume
        Reuse cached items (only missing ones run). Without it every item is recomputed.

    Returns
    -------
    SweepResult
        Rows in point order. On KeyboardInterrupt the pending tasks are cancelled, the table
        of the points done so far is written, and the interrupt propagates.
    """
    from apfcheck.scenario import dumps_scenario
    from apfcheck.sweep.evaluate import evaluate_point

    out = Path(out)
    cache = out / "cache"
    cache.mkdir(parents=True, exist_ok=True)
    path = table_path(out)
    items = tuple(items)
    profile = settings.profile

    manifest = {
        "apfcheck_version": apfcheck.__version__, "base_scenario": base_name,
        "params": [{"path": r.path, "lo": r.lo, "hi": r.hi, "n": r.n, "integer": r.integer,
                    "base": _lookup(base_doc, r.path)} for r in ranges],
        "sample": {"kind": sample.kind, "n": sample.n} if sample else None, "seed": seed,
        "items": list(items), "profile": profile, "points": len(points),
        # Readings the sweep fixes (dropped at every point; see point_scenario).
        "readings_fixed_by_sweep": swept_readings(base_doc, [r.path for r in ranges]),
        "table": path.name,
    }
    _atomic_write_bytes(out / "sweep.json",
                        (json.dumps(manifest, indent=2) + "\n").encode("utf-8"))

    rows: dict[int, dict[str, Any]] = {}
    pending: dict[int, tuple[str, str, dict[str, dict], tuple[str, ...]]] = {}
    invalid = cached_points = 0
    for i, values in enumerate(points):
        try:
            scenario = point_scenario(base_doc, values)
        except InvalidScenario as exc:
            rows[i] = _row(i, values, items, {}, None, str(exc))
            invalid += 1
            continue
        text = dumps_scenario(scenario)
        digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
        have: dict[str, dict] = {}
        if resume:
            for item in items:
                f = cache / f"{cache_key(text, item, profile)}.json"
                if f.exists():
                    try:
                        have[item] = json.loads(f.read_text(encoding="utf-8"))
                    except (OSError, ValueError):
                        pass  # a damaged entry is just missing: recompute it
        missing = tuple(item for item in items if item not in have)
        if missing:
            pending[i] = (text, digest, have, missing)
        else:
            rows[i] = _row(i, values, items, have, digest, None)
            cached_points += 1

    columns: list[str] = []

    def flush() -> None:
        ordered = [rows[k] for k in sorted(rows)]
        for r in ordered:
            for c in r:
                if c not in columns:
                    columns.append(c)
        _write_table(path, ordered, columns)

    flush()
    total = len(points)
    if progress is not None:
        progress(len(rows), total)
    computed = 0
    interrupted = False
    if pending:
        from distributed import as_completed

        futures = {}
        for i, (text, _, _, missing) in pending.items():
            fut = client.submit(evaluate_point, text, missing, settings, pure=False)
            futures[fut] = i
        last_flush = time.monotonic()
        try:
            for fut in as_completed(list(futures)):
                i = futures[fut]
                text, digest, have, missing = pending[i]
                results = dict(have)
                try:
                    got = fut.result()
                except Exception as exc:  # a lost worker or a crash outside the item guard
                    got = {item: {"status": "ERROR", "message": f"{type(exc).__name__}: {exc}"}
                           for item in missing}
                for item, rec in got.items():
                    results[item] = rec
                    if rec.get("status") != "ERROR":
                        _atomic_write_bytes(cache / f"{cache_key(text, item, profile)}.json",
                                            json.dumps(rec).encode("utf-8"))
                rows[i] = _row(i, points[i], items, results, digest, None)
                computed += 1
                if time.monotonic() - last_flush > 1.0:
                    flush()
                    last_flush = time.monotonic()
                if progress is not None:
                    progress(len(rows), total)
        except KeyboardInterrupt:
            interrupted = True
            for fut in futures:
                fut.cancel()
            raise
        finally:
            flush()
    return SweepResult(tuple(rows[k] for k in sorted(rows)), path, total, computed,
                       cached_points, invalid, interrupted, manifest)
