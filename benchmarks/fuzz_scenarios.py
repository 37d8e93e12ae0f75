"""Fuzz the scenario loader with N seeded mutated files, in process, under time and memory limits.

Every file goes through :func:`apfcheck.scenario.load_scenario` exactly as ``apfcheck scenario
check`` reads it.  The sweep classes (:mod:`apfcheck.sweep.mutations`: sweep folders, pavings
and sweep cache entries with forged statuses, markup in every string field, NaN and huge
numbers, wrong types, tables outside the folder, FIFOs) go through
:func:`apfcheck.sweep.mutations.exercise`: ``apfcheck where``'s loaders and renderers, or the
``--resume`` cache reader.  Per file, a time limit stops a slow parse (``--clock cpu``, the default,
counts this process's CPU time with ITIMER_PROF, so other load on a shared machine does not
count against a file; ``--clock wall`` uses SIGALRM on wall-clock time), and the process runs
under an RLIMIT_AS guard so that a runaway allocation becomes a MemoryError (counted as
uncaught) instead of taking the machine down.  The baseline is the median time to load the
``paper`` preset file, timed in the same run.

Targets (``--check`` exits 1 when one is missed): 0 uncaught exceptions, 0 files over the time
limit, peak RSS under 1 GiB, every rejection naming its key or its line and column (for the
sweep classes: its file or field), and 0 injections (markup from a sweep or paving file that an
HTML parser finds live in the rendered section, or a cache entry accepted though edited).

Usage::

    python benchmarks/fuzz_scenarios.py --files 10000 --check

The last line of output is a JSON object with ``files``, ``uncaught``, ``over_time``,
``peak_rss_mb``, ``unnamed_key_messages`` and ``injected`` (plus per-class counts).
"""

from __future__ import annotations

import argparse
import json
import random
import re
import resource
import shutil
import signal
import statistics
import sys
import tempfile
import time
from collections import Counter, defaultdict
from importlib import resources
from pathlib import Path

from apfcheck.errors import InvalidScenario
from apfcheck.scenario import load_scenario
from apfcheck.scenario.mutations import KINDS, materialize, mutate
from apfcheck.sweep import mutations as sweep_mutations

#: Every class, scenario files first; file ``i`` is of class ``ALL_KINDS[i % len(ALL_KINDS)]``.
ALL_KINDS = (*KINDS, *sweep_mutations.KINDS)
#: What :func:`apfcheck.sweep.mutations.exercise` says, as this script counts it.
_SWEEP_OUTCOMES = {"loaded": "loaded", "accepted": "loaded", "rejected": "rejected",
                   "refused": "rejected", "unnamed": "unnamed", "injected": "injected",
                   "forged": "injected"}

_POSITION = re.compile(r"line \d+, column \d+")
RSS_TARGET_MB = 1024.0


class _OverTime(BaseException):
    """Raised by the alarm; a BaseException so no `except Exception` in the loader eats it."""


def _on_alarm(signum, frame):
    raise _OverTime


_CLOCKS = {  # name -> (timer, signal, clock)
    "cpu": (signal.ITIMER_PROF, signal.SIGPROF, time.process_time),
    "wall": (signal.ITIMER_REAL, signal.SIGALRM, time.perf_counter),
}


def _named(err: InvalidScenario) -> bool:
    """Whether a rejection names a key, or a line and column, on one line."""
    return "\n" not in str(err) and (bool(err.key) or bool(_POSITION.search(str(err))))


def _baseline(now, repeats: int = 20) -> float:
    path = Path(str(resources.files("apfcheck.scenario").joinpath("presets/paper.toml")))
    times = []
    for _ in range(repeats):
        t = now()
        load_scenario(path)
        times.append(now() - t)
    return statistics.median(times)


def _guard_memory(limit_mb: float) -> None:
    # Address space, not RSS: allow what is mapped now plus the budget.
    with open("/proc/self/statm") as fh:
        mapped = int(fh.read().split()[0]) * resource.getpagesize()
    limit = mapped + int(limit_mb * 1024 * 1024)
    _soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))


def _warm_sweep_readers() -> None:
    """Import what the sweep classes use (pyarrow, codac) before the memory guard is set."""
    with tempfile.TemporaryDirectory(prefix="apfcheck-fuzz-") as tmp:
        for k, kind in enumerate(sweep_mutations.KINDS):
            m = sweep_mutations.mutate(random.Random(f"warm:{k}"), kind)
            folder = Path(tmp) / str(k)
            folder.mkdir()
            try:
                sweep_mutations.exercise(m, sweep_mutations.materialize(m, folder))
            except Exception:  # counted when the real run meets it
                pass


def _one(i: int, seed: int, tmp: str) -> tuple[str, object, Path, Path]:
    """File ``i``: its class, its mutation, its folder and the path to read."""
    rng = random.Random(f"{seed}:{i}")
    kind = ALL_KINDS[i % len(ALL_KINDS)]
    folder = Path(tmp) / str(i)
    folder.mkdir()
    if kind in sweep_mutations.KINDS:
        m = sweep_mutations.mutate(rng, kind)
        return kind, m, folder, sweep_mutations.materialize(m, folder)
    m = mutate(rng, kind)
    return kind, m, folder, materialize(m, folder)


def _exercise(kind: str, m, path: Path, i: int, examples: list[str]) -> str:
    """Read file ``i`` as the CLI would; what happened, as this script counts it."""
    try:
        if kind in sweep_mutations.KINDS:
            outcome = _SWEEP_OUTCOMES[sweep_mutations.exercise(m, path)]
            if outcome in ("unnamed", "injected") and len(examples) < 10:
                examples.append(f"{kind} #{i}: {outcome}")
            return outcome
        load_scenario(path)
        return "loaded"
    except InvalidScenario as err:
        outcome = "rejected" if _named(err) else "unnamed"
        if outcome == "unnamed" and len(examples) < 10:
            examples.append(f"{kind} #{i}: {err}"[:300])
        return outcome
    except (Exception, RecursionError, MemoryError) as exc:  # the finding itself
        if len(examples) < 10:
            examples.append(f"{kind} #{i}: {type(exc).__name__}: {exc}"[:300])
        return "uncaught"


def run(n_files: int, *, seed: int, time_limit: float, memory_mb: float,
        clock: str = "cpu") -> dict:
    timer, signum, now = _CLOCKS[clock]
    baseline = _baseline(now)
    _warm_sweep_readers()
    _guard_memory(memory_mb)
    per_kind: dict[str, Counter] = defaultdict(Counter)
    slowest: dict[str, float] = defaultdict(float)
    slowest_wall = 0.0
    examples: list[str] = []
    previous = signal.signal(signum, _on_alarm)
    started = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory(prefix="apfcheck-fuzz-") as tmp:
            for i in range(n_files):
                kind, m, folder, path = _one(i, seed, tmp)
                c = per_kind[kind]
                c["files"] += 1
                t, t_wall = now(), time.perf_counter()
                # The alarm can fire anywhere until it is disarmed, inside an except clause
                # too, so it is caught around all of it, disarming included.
                try:
                    try:
                        signal.setitimer(timer, time_limit)
                        outcome = _exercise(kind, m, path, i, examples)
                    finally:
                        signal.setitimer(timer, 0)
                except _OverTime:
                    outcome = "over_time"
                dt = now() - t
                slowest_wall = max(slowest_wall, time.perf_counter() - t_wall)
                if dt > time_limit and outcome != "over_time":
                    outcome = "over_time"  # finished, but late
                c[outcome] += 1
                slowest[kind] = max(slowest[kind], dt)
                if kind in sweep_mutations.KINDS:
                    shutil.rmtree(folder)  # symlinks inside are removed, never followed
                    continue
                if path.is_relative_to(folder):
                    if path.is_dir() and not path.is_symlink():
                        path.rmdir()
                    else:
                        path.unlink()
                folder.rmdir()
    finally:
        signal.signal(signum, previous)
    total = Counter()
    for c in per_kind.values():
        total.update(c)
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    worst = max(slowest.values(), default=0.0)
    return {
        "files": n_files,
        "loaded": total["loaded"],
        "rejected": total["rejected"],
        "uncaught": total["uncaught"],
        "over_time": total["over_time"],
        "peak_rss_mb": round(peak_mb, 1),
        "unnamed_key_messages": total["unnamed"],
        "injected": total["injected"],
        "seconds": round(time.perf_counter() - started, 2),
        "slowest_file_s": round(worst, 4),
        "slowest_file_wall_s": round(slowest_wall, 4),
        "clock": clock,
        "baseline_preset_load_s": round(baseline, 6),
        "slowest_over_baseline": round(worst / baseline, 1) if baseline > 0 else None,
        "time_limit_s": time_limit,
        "seed": seed,
        "per_class": {k: dict(per_kind[k]) | {"slowest_s": round(slowest[k], 4)}
                      for k in ALL_KINDS if k in per_kind},
        "examples": examples,
    }


def _targets_met(r: dict) -> list[str]:
    missed = []
    if r["uncaught"]:
        missed.append(f"{r['uncaught']} uncaught exceptions (target 0)")
    if r["over_time"]:
        missed.append(f"{r['over_time']} files over {r['time_limit_s']} s (target 0)")
    if r["peak_rss_mb"] >= RSS_TARGET_MB:
        missed.append(f"peak RSS {r['peak_rss_mb']} MB (target < {RSS_TARGET_MB:.0f})")
    if r["unnamed_key_messages"]:
        missed.append(f"{r['unnamed_key_messages']} rejections name no key or position "
                      "(target 0)")
    if r["injected"]:
        missed.append(f"{r['injected']} sweep, paving or cache files got through: live markup "
                      "in the rendered section, or an edited cache entry accepted (target 0)")
    return missed


def clock_name(r: dict) -> str:
    return "CPU time" if r["clock"] == "cpu" else "wall time"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--files", type=int, default=10_000, help="how many mutated files")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=10.0, help="seconds per file")
    ap.add_argument("--clock", choices=sorted(_CLOCKS), default="cpu",
                    help="what the time limit counts: this process's CPU time or wall time")
    ap.add_argument("--memory-mb", type=float, default=2048.0,
                    help="address space allowed beyond what is mapped at start (RLIMIT_AS)")
    ap.add_argument("--check", action="store_true", help="exit 1 when a target is missed")
    args = ap.parse_args(argv)
    if args.files < 1:
        ap.error("--files must be at least 1")
    r = run(args.files, seed=args.seed, time_limit=args.time_limit, memory_mb=args.memory_mb,
            clock=args.clock)
    head = f"{'class':<20}{'files':>7}{'loaded':>8}{'rejected':>10}{'uncaught':>10}" \
           f"{'over':>6}{'unnamed':>9}{'injected':>10}{'slowest s':>11}"
    print(head)
    print("-" * len(head))
    for kind, c in r["per_class"].items():
        print(f"{kind:<20}{c.get('files', 0):>7}{c.get('loaded', 0):>8}"
              f"{c.get('rejected', 0):>10}{c.get('uncaught', 0):>10}{c.get('over_time', 0):>6}"
              f"{c.get('unnamed', 0):>9}{c.get('injected', 0):>10}{c['slowest_s']:>11.4f}")
    print("-" * len(head))
    print(f"{r['files']} files in {r['seconds']} s; peak RSS {r['peak_rss_mb']} MB; slowest "
          f"file {r['slowest_file_s']} s ({clock_name(r)}) = {r['slowest_over_baseline']}x the "
          f"preset load ({r['baseline_preset_load_s']} s); slowest wall time "
          f"{r['slowest_file_wall_s']} s")
    for line in r["examples"]:
        print(f"  {line}")
    missed = _targets_met(r)
    for m in missed:
        print(f"target missed: {m}")
    r["targets_met"] = not missed
    print(json.dumps(r, sort_keys=True))
    return 1 if (args.check and missed) else 0


if __name__ == "__main__":
    sys.exit(main())
