"""Certified enumeration vs a dense-grid + Newton baseline, for every goal of both presets.

The baseline is what one would do without intervals: 250 x 250 starts over the arena, 40
vectorised damped-Newton iterations on grad U = 0 (numpy, compiled from the same SymPy model),
points with |grad U| <= 1e-9 (1 + |H|) kept and deduplicated. It proves nothing. Both are timed
in this run, with the models already compiled (compile time is printed apart). The certified
time excludes the mpmath re-validation, which is timed separately. Times are CPU seconds of
this process (``time.process_time``): the machine is shared, and wall time mostly measured the
other jobs; wall seconds are printed too. Everything here is single-threaded.

Last line: one JSON object with per_goal_s_max, speedup_vs_grid_min, points_missed_vs_grid.
"""

from __future__ import annotations

import json
import math
import time

import numpy as np

from apfcheck.equilibria import find_critical_points, scenario_goals
from apfcheck.equilibria.candidates import newton_candidates
from apfcheck.equilibria.certify import interval_model
from apfcheck.equilibria.revalidate import revalidate_report
from apfcheck.scenario import load_scenario


def grid_newton(f, goal, bounds, n=250):
    xmin, xmax, ymin, ymax = bounds
    xs, ys = np.linspace(xmin, xmax, n), np.linspace(ymin, ymax, n)
    starts = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    return newton_candidates(f, starts, goal, bounds, iterations=40)


def matched(p, report) -> bool:
    for cp in report.critical_points:
        if cp.ring is not None:
            if abs(math.dist(p, cp.ring.center) - cp.ring.radius) < 1e-6:
                return True
        elif math.dist(p, cp.point) < 1e-6:
            return True
    return False


def main() -> None:
    rows = []
    for name in ("paper", "paper-code"):
        s = load_scenario(name)
        t = time.perf_counter()
        im = interval_model(s)
        _ = (im.gradient_function, im.hessian_function, im.directional_function, im.model.numpy,
             im._dphi, im._d2phi, im._exact_groups, im.group_gradient_functions)
        print(f"{name}: model compiled in {time.perf_counter() - t:.2f} s (once per scenario)")
        for spec, goal in scenario_goals(s):
            w, t = time.perf_counter(), time.process_time()
            rep = find_critical_points(s, goal, revalidate=False)
            t_cert, w_cert = time.process_time() - t, time.perf_counter() - w
            t = time.process_time()
            rep = revalidate_report(s, rep)
            t_reval = time.process_time() - t
            w, t = time.perf_counter(), time.process_time()
            base = grid_newton(im.model.numpy, goal, s.arena.bounds)
            t_grid, w_grid = time.process_time() - t, time.perf_counter() - w
            missed = sum(not matched(p, rep) for p in base)
            distinct = len(rep.critical_points)
            rows.append((name, spec, t_cert, t_reval, t_grid, t_grid / t_cert, missed,
                         distinct, len(base), rep.complete, w_cert, w_grid))
    print(f"{'scenario':<11}{'goal':<8}{'cert s':>8}{'reval s':>9}{'grid s':>8}{'ratio':>7}"
          f"{'missed':>8}{'points':>8}{'grid pts':>9}{'complete':>10}{'wall c/g':>14}")
    for r in rows:
        print(f"{r[0]:<11}{r[1]:<8}{r[2]:>8.3f}{r[3]:>9.3f}{r[4]:>8.3f}{r[5]:>7.2f}{r[6]:>8d}"
              f"{r[7]:>8d}{r[8]:>9d}{r[9]!s:>10}{r[10]:>7.2f}/{r[11]:<6.2f}")
    print("cert/grid/reval columns are CPU seconds; 'wall c/g' is wall time, cert/grid")
    print("grid pts counts distinct grid-Newton points (a ring shows up as many points)")
    print(json.dumps({"per_goal_s_max": round(max(r[2] for r in rows), 4),
                      "speedup_vs_grid_min": round(min(r[5] for r in rows), 3),
                      "points_missed_vs_grid": int(sum(r[6] for r in rows))}))


if __name__ == "__main__":
    main()
