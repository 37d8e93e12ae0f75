"""The README's quick audit (both presets, sensitivity pass included), timed as whole processes:
serially (the baseline), on 2 worker processes, and on 2 workers with two busy loops pinned
beside it; checks that all three write the same report.json.

Run it on an idle machine: the ratios are only meaningful there.  The last line is JSON with
``verify_quick_s`` (2 workers, target <= 60), ``workers_scaling_2`` (serial / 2 workers,
target >= 1.7), ``verify_loaded_identical``, ``workers_identical``, ``cache_hits`` (hits of
the scenario-keyed caches in the serial run: sub-computations that later claims and the
re-runs did not repeat) and ``enumeration_cache_hits`` (certified enumerations reused by a
re-run whose reading changes no key the enumeration reads).

    python benchmarks/bench_verify.py [--skip-loaded]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# The serial run reports the caches' hits of its own process.
SERIAL = """
import json, sys
from apfcheck.cli import run
from apfcheck.scenario.tracing import cache_stats
code = run(["verify", "--out", sys.argv[1], "--workers", "1"])
print("CACHE " + json.dumps(cache_stats()))
sys.exit(code)
"""


@contextlib.contextmanager
def busy_loops(count: int = 2):
    cores = sorted(os.sched_getaffinity(0))
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(count)]
    for i, p in enumerate(procs):
        os.sched_setaffinity(p.pid, {cores[i % len(cores)]})
    try:
        yield
    finally:
        for p in procs:
            p.kill()
            p.wait()


def timed(args: list[str]) -> tuple[float, str]:
    t0 = time.perf_counter()
    proc = subprocess.run(args, cwd=ROOT, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"bench_verify: {' '.join(args[:4])} exited {proc.returncode}: "
                 f"{proc.stderr.strip().splitlines()[-1:]}")
    return seconds, proc.stdout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-loaded", action="store_true",
                        help="leave out the run with two busy loops beside it")
    args = parser.parse_args()
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp)
        serial_s, out = timed([sys.executable, "-c", SERIAL, str(base / "serial")])
        stats = json.loads(next(line for line in out.splitlines()
                                if line.startswith("CACHE "))[6:])
        verify = [sys.executable, "-m", "apfcheck.cli", "verify"]
        two_s, _ = timed([*verify, "--out", str(base / "two"), "--workers", "2"])
        loaded_s = None
        if not args.skip_loaded:
            with busy_loops(2):
                loaded_s, _ = timed([*verify, "--out", str(base / "loaded"), "--workers", "2"])
        ref = (base / "serial" / "report.json").read_bytes()
        same_two = (base / "two" / "report.json").read_bytes() == ref
        same_loaded = None if loaded_s is None else \
            (base / "loaded" / "report.json").read_bytes() == ref
    scaling = serial_s / two_s
    print(f"cores: {os.cpu_count()}, load average before the runs {load:.1f} "
          "(the ratios mean something only on an idle machine)")
    print(f"serial (1 worker, the baseline): {serial_s:.1f} s; 2 workers: {two_s:.1f} s "
          f"(target <= 60); scaling {scaling:.2f} (target >= 1.7)")
    if loaded_s is not None:
        print(f"2 workers beside two busy loops: {loaded_s:.1f} s, report.json identical to "
              f"the serial one: {same_loaded}")
    print(f"2 workers' report.json identical to the serial one: {same_two}")
    print(f"scenario-keyed caches in the serial run: {stats['hits']} hits, "
          f"{stats['misses']} misses over {stats['caches']} caches")
    for name, c in stats["by_function"].items():
        print(f"  {name}: {c['hits']} hits, {c['misses']} misses")
    enumeration = stats["by_function"].get("apfcheck.equilibria.certify._enumerate_cached",
                                           {"hits": None})
    print(json.dumps({"verify_quick_s": round(two_s, 1), "verify_serial_s": round(serial_s, 1),
                      "workers_scaling_2": round(scaling, 2),
                      "verify_loaded_s": None if loaded_s is None else round(loaded_s, 1),
                      "verify_loaded_identical": same_loaded, "workers_identical": same_two,
                      "cache_hits": stats["hits"], "cache_misses": stats["misses"],
                      "enumeration_cache_hits": enumeration["hits"],
                      "load_average": round(load, 2)}))


if __name__ == "__main__":
    main()
