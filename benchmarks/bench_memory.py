"""Memory a simulation needs: the budget's estimate against the peak RSS of real runs.

``apfcheck simulate`` refuses a run whose estimated memory (``limits.sim_cost``) is over
``SIM_MEMORY_BUDGET_BYTES`` unless ``--force``.  The estimate is only worth its name if it
tracks what a run really takes, so this script runs ``apfcheck simulate --force`` in a fresh
process per configuration (robots on a grid in an arena that fits them, one fire per 100
robots, a few steps) and reads the peak resident set size the kernel reports for that child
(``wait4``), then prints estimate / measured.

Run::

    .venv/bin/python benchmarks/bench_memory.py                      # 100 ... 3000 robots
    .venv/bin/python benchmarks/bench_memory.py --robots 10000 --steps 20
    .venv/bin/python benchmarks/bench_memory.py --allocation fixed-order --record

Each configuration prints one line; the last line is one JSON object with ``runs`` (robots,
allocation, record, estimate_bytes, measured_bytes, ratio) and ``worst_ratio_error``.
The measurements ``tests/unit/scenario/test_memory_estimate.py`` holds were taken with it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from apfcheck.scenario import limits, load_scenario


def scenario_text(robots: int, *, allocation: str, steps: int, filter: str) -> str:
    """A scenario of ``robots`` robots on a grid, spaced 3 radii, in an arena that holds them,
    with one fire per 100 robots."""
    radius = 0.055
    side = math.ceil(math.sqrt(robots))
    gap = 6 * radius
    half = side * gap / 2 + 1.0
    pos = [[-half + 1.0 + gap * (k % side) + gap / 2, -half + 1.0 + gap * (k // side) + gap / 2]
           for k in range(robots)]
    fires = max(1, robots // 100)
    xs = [-half + 0.5 + (2 * half - 1) * (f + 0.5) / fires for f in range(fires)]
    fire_rows = "".join(f"[[fires]]\ncenter = [{x:.6f}, {half - 0.5:.6f}]\nradius = 0.21\n"
                        for x in xs)
    return (f'name = "memory-{robots}"\n[arena]\nbounds = [{-half}, {half}, {-half}, {half}]\n'
            f"[checks]\nbounds = [{-half}, {half}, {-half}, {half}]\n" + fire_rows
            + f"[robots]\ncount = {robots}\nradius = {radius}\n"
            f"battery = [{', '.join(['90.0'] * robots)}]\n"
            f"positions = [{', '.join(f'[{x:.6f}, {y:.6f}]' for x, y in pos)}]\n"
            f'[sim]\nsteps = {steps}\nallocation = "{allocation}"\nfilter = "{filter}"\n')


def measure(path: Path, out: Path, *, record: bool) -> tuple[int, float]:
    """Peak RSS in bytes and wall seconds of ``apfcheck simulate --force`` on ``path``."""
    args = [sys.executable, "-m", "apfcheck.cli", "simulate", "--scenario", str(path),
            "--force", "--json", str(out / "out.json")]
    if record:
        args += ["--plot", str(out / "traj.png")]
    t0 = time.perf_counter()
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env={**os.environ, "APFCHECK_PROGRESS": "0"})
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode()
    proc.stderr.close()
    if proc.returncode != 0:
        raise SystemExit(f"simulate failed ({proc.returncode}): {err.strip()}")
    return usage.ru_maxrss * 1024, time.perf_counter() - t0  # ru_maxrss is in KiB on Linux


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default="100,1000,3000",
                    help="comma-separated robot counts (default 100,1000,3000)")
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--allocation", default="nearest-energy",
                    choices=("nearest-energy", "nearest", "fixed-order"))
    ap.add_argument("--filter", default="none", choices=("none", "robotarium", "cbf"))
    ap.add_argument("--record", action="store_true", help="keep traces (simulate --plot)")
    args = ap.parse_args()
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for robots in (int(r) for r in args.robots.split(",")):
            path = folder / f"memory-{robots}.toml"
            path.write_text(scenario_text(robots, allocation=args.allocation, steps=args.steps,
                                          filter=args.filter))
            s = load_scenario(str(path))
            estimate = limits.sim_cost(robots=robots, steps=s.sim.steps + s.sim.startup_steps,
                                       repellers=len(s.trees), fires=len(s.fires),
                                       record=args.record, allocation=s.sim.allocation,
                                       filter=s.sim.filter)[0]
            measured, wall = measure(path, folder, record=args.record)
            ratio = estimate / measured
            runs.append({"robots": robots, "steps": args.steps, "allocation": args.allocation,
                         "filter": args.filter, "record": args.record,
                         "estimate_bytes": estimate, "measured_bytes": measured,
                         "ratio": round(ratio, 3), "wall_s": round(wall, 1)})
            print(f"{robots:6d} robots x {args.steps} steps ({args.allocation}, filter "
                  f"{args.filter}{', recorded' if args.record else ''}): estimate "
                  f"{estimate / 2**20:8.1f} MiB, measured peak RSS {measured / 2**20:8.1f} MiB, "
                  f"estimate / measured {ratio:.3f}  ({wall:.0f} s)", flush=True)
    worst = max(abs(r["ratio"] - 1) for r in runs)
    print(json.dumps({"runs": runs, "worst_ratio_error": round(worst, 3)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
