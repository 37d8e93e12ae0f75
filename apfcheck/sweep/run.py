"""The sweep driver: points to Dask tasks, a content-addressed cache, an incremental table.

Layout of the output folder ``DIR``::

    DIR/sweep.json           what was swept (params, sample, items, profile, counts)
    DIR/sweep.parquet        one row per finished point (sweep.jsonl without pyarrow)
    DIR/cache/<sha256>.json  one item (claim or measure) of one point

A cache key is the SHA-256 of the apfcheck version, the settings profile, the item and the
point's scenario TOML, so ``--resume`` (or any later sweep that meets the same point) re-runs
only what is missing, and a new apfcheck version never reuses old results. Each entry is
sealed (:func:`seal_cache_entry`): it names its key, its item, the apfcheck version and the
SHA-256 of apfcheck's own source (:func:`code_sha256`), and carries the SHA-256 of all that
and the record. ``--resume`` refuses, and recomputes, an entry whose seal does not match (an
edited, truncated or hand-made entry), one written by other apfcheck code, and one whose
record falls outside :func:`apfcheck.sweep.schema.check_record` (a status outside the verdict
set, a number that is not finite). The seal is a checksum, not a signature: it stops edits
and damage, not someone who recomputes it. The table is
rewritten atomically (temporary file, then ``os.replace``) as points finish, so an interrupted
sweep leaves a valid table of the points done so far. Tasks go to a ``distributed.Client``;
this module never schedules anything itself.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import apfcheck
from apfcheck.errors import InvalidScenario
from apfcheck.fileio import write_atomic
from apfcheck.sweep.limits import MAX_CACHE_ENTRY_BYTES
from apfcheck.sweep.params import ParamRange, Sample, lookup_path, point_scenario, swept_readings
from apfcheck.sweep.schema import check_record, loads_strict

__all__ = ["CACHE_FORMAT", "REFUSALS", "SweepResult", "cache_key", "code_sha256",
           "open_cache_entry", "read_table", "run_sweep", "seal_cache_entry", "sweep_manifest",
           "table_path", "table_row"]

#: ``format`` of a sealed cache entry. Entries without it (older apfcheck) are refused.
CACHE_FORMAT = "apfcheck.sweep-cache/2"
#: Why ``--resume`` refuses a cache entry: ``damaged`` (unreadable, not strict JSON, not
#: sealed, or its seal does not match: edited by hand), ``other-code`` (sealed by another
#: apfcheck version or source), ``schema`` (sealed, but a value is outside the schema).
REFUSALS = ("damaged", "other-code", "schema")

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
    #: Cache entries ``--resume`` refused (and recomputed), by reason (:data:`REFUSALS`).
    refused: Mapping[str, int] = field(default_factory=dict)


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


@lru_cache(maxsize=1)
def code_sha256() -> str:
    """SHA-256 of apfcheck's own source: every ``.py`` file of the package, by relative path.

    Part of every cache entry's seal, so a sweep after an edit of apfcheck itself (same
    version number, other code) recomputes instead of reusing what the old code found.

    Examples
    --------
    >>> len(code_sha256()), code_sha256() == code_sha256()
    (64, True)
    """
    root = Path(apfcheck.__file__).resolve().parent
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        h.update(f.relative_to(root).as_posix().encode("utf-8") + b"\0")
        h.update(f.read_bytes() + b"\0")
    return h.hexdigest()


def _seal_digest(body: Mapping[str, Any]) -> str:
    canonical = json.dumps({k: v for k, v in body.items() if k != "sha256"}, sort_keys=True,
                           separators=(",", ":"), ensure_ascii=True, allow_nan=False)
    return hashlib.sha256(canonical.encode("ascii")).hexdigest()


def seal_cache_entry(key: str, item: str, record: Mapping[str, Any]) -> bytes:
    """The bytes of a cache entry: ``record`` with its key, item, code version and seal.

    Examples
    --------
    >>> import json
    >>> entry = json.loads(seal_cache_entry("k", "measure:x", {"a": 1}))
    >>> sorted(entry)
    ['apfcheck_version', 'code_sha256', 'format', 'item', 'key', 'record', 'sha256']
    """
    body = {"format": CACHE_FORMAT, "key": key, "item": item,
            "apfcheck_version": apfcheck.__version__, "code_sha256": code_sha256(),
            "record": dict(record)}
    body["sha256"] = _seal_digest(body)
    return (json.dumps(body, allow_nan=False) + "\n").encode("utf-8")


def open_cache_entry(path: Path, key: str, item: str) -> tuple[dict | None, str | None]:
    """``(record, None)`` for a sound entry, ``(None, None)`` when there is none, else
    ``(None, reason)`` with the reason one of :data:`REFUSALS`.

    Only a regular file of at most ``MAX_CACHE_ENTRY_BYTES`` is read (a FIFO or device put in
    the cache cannot stall the sweep).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> rec = {"status": "REFUTED", "robustness": "robust", "message": "m"}
    >>> _ = (d / "k.json").write_bytes(seal_cache_entry("k", "claim:c", rec))
    >>> open_cache_entry(d / "k.json", "k", "claim:c")[0] == rec
    True
    >>> text = (d / "k.json").read_text().replace("REFUTED", "PROVED")
    >>> _ = (d / "k.json").write_text(text)
    >>> open_cache_entry(d / "k.json", "k", "claim:c")
    (None, 'damaged')
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None, None
    except OSError:
        return None, "damaged"
    if not stat.S_ISREG(st.st_mode) or st.st_size > MAX_CACHE_ENTRY_BYTES:
        return None, "damaged"
    try:
        with open(path, "rb") as fh:
            body = loads_strict(fh.read(MAX_CACHE_ENTRY_BYTES + 1).decode("utf-8"))
    except (OSError, ValueError, RecursionError):  # unreadable, not UTF-8 or JSON, NaN
        return None, "damaged"
    if (not isinstance(body, dict) or body.get("format") != CACHE_FORMAT
            or body.get("sha256") != _seal_digest(body)
            or body.get("key") != key or body.get("item") != item):
        return None, "damaged"
    if (body.get("apfcheck_version") != apfcheck.__version__
            or body.get("code_sha256") != code_sha256()):
        return None, "other-code"
    if check_record(item, body.get("record")) is not None:
        return None, "schema"
    return body["record"], None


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
        write_atomic(path, buf.getvalue())
    else:
        text = "".join(json.dumps(r, sort_keys=False) + "\n" for r in full)
        write_atomic(path, text.encode("utf-8"))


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


def table_row(index: int, values: Mapping[str, Any], items: Sequence[str],
              results: Mapping[str, dict], scenario_hash: str | None,
              reason: str | None) -> dict[str, Any]:
    """Row ``index`` of the sweep table: the point's values, its validity (``reason`` is why
    it is invalid) and, per item, the columns of its result (a claim's status, robustness,
    message and key evidence; a measure's values)."""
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


def sweep_manifest(base_doc: Mapping[str, Any], ranges: Sequence[ParamRange],
                   items: Sequence[str], *, n_points: int, sample: Sample | None, seed: int,
                   profile: str, base_name: str, table: str) -> dict[str, Any]:
    """What ``DIR/sweep.json`` holds: what was swept, how, and the table's file name.

    Examples
    --------
    >>> m = sweep_manifest({"potential": {"k_rep": 0.3}},
    ...                    [ParamRange("potential.k_rep", 0.1, 0.4, 4)], ["measure:simulate"],
    ...                    n_points=4, sample=None, seed=0, profile="quick", base_name="x",
    ...                    table="sweep.parquet")
    >>> m["params"][0]["base"], m["table"]
    (0.3, 'sweep.parquet')
    """
    return {
        "apfcheck_version": apfcheck.__version__, "base_scenario": base_name,
        "params": [{"path": r.path, "lo": r.lo, "hi": r.hi, "n": r.n, "integer": r.integer,
                    "base": lookup_path(base_doc, r.path)} for r in ranges],
        "sample": {"kind": sample.kind, "n": sample.n} if sample else None, "seed": seed,
        "items": list(items), "profile": profile, "points": n_points,
        # Readings the sweep fixes (dropped at every point; see point_scenario).
        "readings_fixed_by_sweep": swept_readings(base_doc, [r.path for r in ranges]),
        "table": table,
    }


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
        An entry that fails its seal or the schema (:func:`open_cache_entry`) is refused,
        recomputed and counted in ``SweepResult.refused``.

    Returns
    -------
    SweepResult
        Rows in point order. On KeyboardInterrupt the pending tasks are cancelled, the table
        of the points done so far is written, and the interrupt propagates.
    """
    out = Path(out)
    cache = out / "cache"
    cache.mkdir(parents=True, exist_ok=True)
    items = tuple(items)
    table = _Table(table_path(out))
    manifest = sweep_manifest(base_doc, ranges, items, n_points=len(points), sample=sample,
                              seed=seed, profile=settings.profile, base_name=base_name,
                              table=table.path.name)
    write_atomic(out / "sweep.json", (json.dumps(manifest, indent=2) + "\n").encode("utf-8"))
    plan = _plan_points(base_doc, points, items, cache, settings.profile, resume=resume)
    table.rows.update(plan.rows)
    table.flush()
    total = len(points)
    if progress is not None:
        progress(len(table.rows), total)
    computed = 0
    if plan.pending:
        computed = _compute(plan.pending, points, items, cache, table, client=client,
                            settings=settings, progress=progress)
    return SweepResult(table.ordered(), table.path, total, computed, plan.cached, plan.invalid,
                       manifest=manifest,
                       refused={r: plan.refused[r] for r in REFUSALS if plan.refused[r]})


@dataclass
class _Table:
    """The rows done so far, by point index, and the table file they are written to.

    ``columns`` grows in the order columns first appear, so a rewrite keeps earlier columns
    where they were.
    """

    path: Path
    rows: dict[int, dict[str, Any]] = field(default_factory=dict)
    columns: list[str] = field(default_factory=list)

    def ordered(self) -> tuple[dict[str, Any], ...]:
        return tuple(self.rows[k] for k in sorted(self.rows))

    def flush(self) -> None:
        ordered = self.ordered()
        for r in ordered:
            for c in r:
                if c not in self.columns:
                    self.columns.append(c)
        _write_table(self.path, ordered, self.columns)


@dataclass(frozen=True)
class _Pending:
    """A point with items left to compute: its scenario TOML and hash, what the cache had."""

    text: str
    digest: str
    have: dict[str, dict]
    missing: tuple[str, ...]


@dataclass
class _Plan:
    """The points sorted before any task runs: rows already final (invalid or fully cached),
    the points that need work, and the counts."""

    rows: dict[int, dict[str, Any]] = field(default_factory=dict)
    pending: dict[int, _Pending] = field(default_factory=dict)
    invalid: int = 0
    cached: int = 0
    refused: Counter[str] = field(default_factory=Counter)


def _cached_records(text: str, items: Sequence[str], cache: Path, profile: str,
                    refused: Counter[str]) -> dict[str, dict]:
    """The items of one point that ``cache`` holds sound entries for; refusals are counted
    in ``refused`` (and recomputed, like a missing entry)."""
    have: dict[str, dict] = {}
    for item in items:
        key = cache_key(text, item, profile)
        record, why = open_cache_entry(cache / f"{key}.json", key, item)
        if record is not None:
            have[item] = record
        elif why is not None:
            refused[why] += 1
    return have


def _plan_points(base_doc: Mapping[str, Any], points: Sequence[Mapping[str, Any]],
                 items: tuple[str, ...], cache: Path, profile: str, *, resume: bool) -> _Plan:
    """Each point's scenario and, with ``resume``, its cached items."""
    from apfcheck.scenario import dumps_scenario

    plan = _Plan()
    for i, values in enumerate(points):
        try:
            scenario = point_scenario(base_doc, values)
        except InvalidScenario as exc:
            plan.rows[i] = table_row(i, values, items, {}, None, str(exc))
            plan.invalid += 1
            continue
        text = dumps_scenario(scenario)
        digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
        have = _cached_records(text, items, cache, profile, plan.refused) if resume else {}
        missing = tuple(item for item in items if item not in have)
        if missing:
            plan.pending[i] = _Pending(text, digest, have, missing)
        else:
            plan.rows[i] = table_row(i, values, items, have, digest, None)
            plan.cached += 1
    return plan


def _task_results(fut, job: _Pending, cache: Path, profile: str) -> dict[str, dict]:
    """The point's records: the cached ones and what the task returned, which is cached
    when a later ``--resume`` would accept it (never an ERROR)."""
    results = dict(job.have)
    try:
        got = fut.result()
    except Exception as exc:  # a lost worker or a crash outside the item guard
        got = {item: {"status": "ERROR", "message": f"{type(exc).__name__}: {exc}"}
               for item in job.missing}
    for item, rec in got.items():
        results[item] = rec
        if rec.get("status") != "ERROR" and check_record(item, rec) is None:
            key = cache_key(job.text, item, profile)
            write_atomic(cache / f"{key}.json", seal_cache_entry(key, item, rec))
    return results


def _compute(pending: Mapping[int, _Pending], points: Sequence[Mapping[str, Any]],
             items: tuple[str, ...], cache: Path, table: _Table, *, client, settings,
             progress: Progress | None) -> int:
    """Submit one task per pending point, fill ``table`` as they finish (rewriting the file
    at most once a second, and once at the end); return how many points were computed.

    On KeyboardInterrupt the pending tasks are cancelled, the table is written and the
    interrupt propagates.
    """
    from distributed import as_completed

    from apfcheck.sweep.evaluate import evaluate_point

    futures = {client.submit(evaluate_point, job.text, job.missing, settings, pure=False): i
               for i, job in pending.items()}
    computed = 0
    total = len(points)
    last_flush = time.monotonic()
    try:
        for fut in as_completed(list(futures)):
            i = futures[fut]
            results = _task_results(fut, pending[i], cache, settings.profile)
            table.rows[i] = table_row(i, points[i], items, results, pending[i].digest, None)
            computed += 1
            if time.monotonic() - last_flush > 1.0:
                table.flush()
                last_flush = time.monotonic()
            if progress is not None:
                progress(len(table.rows), total)
    except KeyboardInterrupt:
        for fut in futures:
            fut.cancel()
        raise
    finally:
        table.flush()
    return computed
