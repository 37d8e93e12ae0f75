"""Sweep throughput, worker scaling and certified-paving time.

Prints a table and, last, one JSON line with:

* ``scaling_2_workers``: wall time of ``--points`` points of the paper-code false-minimum
  sweep (``--measure equilibria``, every goal; 24 x 24 grid over (k_rep, rho0)) on a 1-worker
  LocalCluster divided by their time on a 2-worker one (target >= 1.8; meaningful only on a
  machine with 2 idle cores). The points are a stratified sample of the grid (one per k_rep
  row, the rho0 column stepping by 5 modulo 24, so every column is met too): the grid's cost
  varies about 10x across rho0, and the first row alone would flatter the rate.
* ``points_per_min``: points per minute of that sample on the 2-worker LocalCluster, and
  ``grid_24x24_min_extrapolated``: the whole grid's minutes at that rate (target <= 5).
  With ``--full`` the whole grid is run on 2 workers and ``grid_24x24_min`` is measured.
* ``region_s``: seconds of a two-parameter certified paving at depth 6 (one tree, dock goal,
  k_rep x rho0), ``region_fractions`` its proved/refuted/undecided shares.

Run: ``python benchmarks/bench_sweep.py [--points N] [--full] [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from apfcheck.scenario import load_scenario, parse
from apfcheck.scenario.io import _to_document
from apfcheck.settings import get_profile
from apfcheck.sweep.params import Sample, parse_param, sample_points
from apfcheck.sweep.region import pave
from apfcheck.sweep.run import run_sweep


def _stratified(points: list, n: int, side: int = 24) -> list:
    """``n`` points of a ``side`` x ``side`` grid (row-major): row ``i``, column ``5 i mod side``.

    >>> [p for p in _stratified(list(range(16)), 4, side=4)]
    [0, 5, 10, 15]
    """
    return [points[i * side + (5 * i) % side] for i in range(min(n, side))]


def _timed_sweep(doc, specs, items, workers: int, *, limit: int | None = None) -> tuple[float, int]:
    from distributed import Client, LocalCluster

    ranges = [parse_param(s, doc) for s in specs]
    points = sample_points(ranges, Sample("grid"))
    if limit is not None:
        points = _stratified(points, limit)
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        # Warm every worker (imports, numba cache) outside the timed region.
        client.run(lambda: __import__("apfcheck.sweep.evaluate"))
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            run_sweep(doc, ranges, points, items, Path(tmp), client=client,
                      settings=get_profile("quick"))
            return time.perf_counter() - t0, len(points)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=24,
                    help="measured points of the 24x24 grid (stratified, at most 24)")
    ap.add_argument("--full", action="store_true", help="also run the whole grid on 2 workers")
    ap.add_argument("--depth", type=int, default=6)
    ap.add_argument("--quick", action="store_true", help="smaller scaling sweep and depth 3")
    args = ap.parse_args()

    # The same points of the paper-code false-minimum sweep (--measure equilibria, every
    # goal) on 1 and on 2 workers: the scaling, and the 2-worker rate for points_per_min.
    pc = _to_document(load_scenario("paper-code"))
    grid = ["potential.k_rep=0.1:0.4:24", "potential.rho0=0.15:0.3:24"]
    limit = 4 if args.quick else max(1, min(24, args.points))
    t1, measured = _timed_sweep(pc, grid, ("measure:equilibria",), 1, limit=limit)
    tg, _ = _timed_sweep(pc, grid, ("measure:equilibria",), 2, limit=limit)
    scaling = t1 / tg
    pts = measured
    ppm = measured / tg * 60
    grid_min = 576 / ppm
    full_min = None
    if args.full:
        full_s, _ = _timed_sweep(pc, grid, ("measure:equilibria",), 2)
        full_min = full_s / 60

    depth = 3 if args.quick else args.depth
    s = parse({"name": "one-tree", "trees": [{"center": [0.0, 0.0], "radius": 0.05}],
               "robots": {"count": 1, "battery": [80]}, "dock": {"center": [0.8, 0.0]}})
    t0 = time.perf_counter()
    paving = pave(s, {"k_rep": (0.05, 0.3), "rho0": (0.1, 0.3)}, depth=depth, refute=False)
    region_s = time.perf_counter() - t0
    fr = paving.to_json_dict()["fractions"]

    print(f"cores: {os.cpu_count()}, load average {os.getloadavg()[0]:.1f} "
          "(other processes share the machine: scaling is only meaningful when idle)")
    print(f"scaling ({pts} paper-code points, equilibria for every goal): 1 worker {t1:.1f} s, "
          f"2 workers {tg:.1f} s, ratio {scaling:.2f} (target >= 1.8)")
    print(f"paper-code false-minimum sweep: {measured} of 576 points in {tg:.1f} s on 2 workers "
          f"= {ppm:.1f} points/min; whole 24x24 grid extrapolated {grid_min:.1f} min "
          "(target <= 5)")
    if full_min is not None:
        print(f"whole 24x24 grid on 2 workers: {full_min:.2f} min (target <= 5)")
    print(f"certified paving depth {depth}: {region_s:.1f} s, {len(paving.boxes)} boxes, {fr}")
    print(json.dumps({"scaling_2_workers": round(scaling, 3), "points_per_min": round(ppm, 2),
                      "points_measured": measured,
                      "grid_24x24_min_extrapolated": round(grid_min, 2),
                      "grid_24x24_min": None if full_min is None else round(full_min, 2),
                      "region_s": round(region_s, 2), "region_depth": depth,
                      "region_fractions": fr, "load_average": round(os.getloadavg()[0], 2)}))


if __name__ == "__main__":
    main()
