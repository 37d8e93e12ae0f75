"""Certified enumeration vs a dense-grid + Newton baseline, for every goal of both presets.

The baseline is what one would do without intervals: 250 x 250 starts over the arena, 40
vectorised damped-Newton iterations on grad U = 0 (numpy, compiled from the same SymPy model),
points with |grad U| <= 1e-9 (1 + |H|) kept and deduplicated. It proves nothing. Both are timed
in this run, with the models already compiled (compile time is printed apart). The certified
time excludes the mpmath re-validation, which is timed separately. Times are CPU seconds of
this process (``time.process_time``): the machine is shared, and wall time mostly measured the
other jobs; wall seconds are printed too. Everything here is single-threaded.

A second table times the navigation function at high kappa (issue 19): the sphere world of
examples/navigation-function with kappa = 10 and its three trees, certified on the scale-free
map ``kappa beta grad(gamma) - gamma grad(beta)`` (:mod:`apfcheck.equilibria.scale_free`), against
the same paving run on the enclosures of grad U itself with a box budget (what it did before:
0 % settled after 73,472 boxes), and against the grid-Newton baseline. The grad-U run settles
almost nothing, so its row gives the share it settled and its cost per box; the ratio is the
cost per box, grad U / scale-free.

``--only presets`` or ``--only navigation`` runs one table. Last line: one JSON object with
per_goal_s_max, speedup_vs_grid_min, points_missed_vs_grid (presets), and navigation_kappa10_s,
navigation_kappa10_complete, navigation_kappa10_types, navigation_per_box_ratio,
navigation_points_missed_vs_grid (navigation). Compilation is timed apart, as above.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import time
from pathlib import Path

import numpy as np

from apfcheck.equilibria import certify, find_critical_points, scenario_goals
from apfcheck.equilibria.candidates import newton_candidates
from apfcheck.equilibria.certify import interval_model
from apfcheck.equilibria.intervals import interval_model_for
from apfcheck.equilibria.revalidate import revalidate_report
from apfcheck.scenario import load_scenario, loads_scenario

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "navigation-function" / "scenario.toml"
#: Boxes the grad-U paving gets in the navigation table (about 50 ms each at kappa = 10).
GRAD_U_BOXES = 200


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


@contextlib.contextmanager
def _paving_on_grad_u(model):
    # The enumeration before issue 19: the same branch and prune, on the enclosures of grad U
    # (interval_model_for) instead of the scale-free map.
    saved = certify._interval_model_cached
    certify._interval_model_cached = lambda scenario, parked: model
    try:
        yield
    finally:
        certify._interval_model_cached = saved


def navigation(kappa: int = 10) -> dict:
    s = loads_scenario(EXAMPLE.read_text().replace("kappa = 2", f"kappa = {kappa}"))
    goal = tuple(s.dock.center)
    w = time.perf_counter()
    im = interval_model(s)
    _ = (im.gradient_function, im.hessian_function, im.directional_function,
         im._smooth_functions, im.newton_field, im.model.numpy)
    print(f"\nscale-free map compiled in {time.perf_counter() - w:.2f} s (not timed below)")
    w, t = time.perf_counter(), time.process_time()
    rep = find_critical_points(s, goal, revalidate=True)
    t_cert, w_cert = time.process_time() - t, time.perf_counter() - w
    types = sorted(cp.type for cp in rep.critical_points)
    w = time.perf_counter()
    old_model = interval_model_for(s)
    _ = (old_model.gradient_function, old_model.hessian_function,
         old_model.directional_function, old_model._smooth_functions, old_model.model.numpy)
    print(f"\ngrad U enclosures compiled in {time.perf_counter() - w:.2f} s (not timed below)")
    with _paving_on_grad_u(old_model):
        w, t = time.perf_counter(), time.process_time()
        old = find_critical_points(s, goal, revalidate=False, max_boxes=GRAD_U_BOXES)
        t_old, w_old = time.process_time() - t, time.perf_counter() - w
    # Settled: the arena minus the boxes the budget left undecided.
    xmin, xmax, ymin, ymax = s.arena.bounds
    left = sum((b[0][1] - b[0][0]) * (b[1][1] - b[1][0]) for b in old.undecided)
    old_settled = 1.0 - left / ((xmax - xmin) * (ymax - ymin))
    w, t = time.perf_counter(), time.process_time()
    base = grid_newton(im.model.numpy, goal, s.arena.bounds)
    t_grid = time.process_time() - t
    # Newton on U's formula also converges inside the obstacles, which are not in the domain.
    free = [p for p in base if all(math.dist(p, c) > r for c, r in im.bodies)]
    missed = sum(not matched(p, rep) for p in free)
    per_box_new = t_cert / rep.stats["boxes"]
    per_box_old = t_old / old.stats["boxes"]
    print(f"\nnavigation function, kappa = {kappa}, 3 trees, goal dock {list(goal)}")
    print(f"{'enclosures of':<24}{'CPU s':>8}{'wall s':>8}{'boxes':>8}{'settled':>9}"
          f"{'complete':>10}  types")
    print(f"{'scale-free map F':<24}{t_cert:>8.2f}{w_cert:>8.2f}{rep.stats['boxes']:>8d}"
          f"{'100%':>9}{rep.complete!s:>10}  {', '.join(types)}")
    print(f"{'grad U (budget)':<24}{t_old:>8.2f}{w_old:>8.2f}{old.stats['boxes']:>8d}"
          f"{100 * old_settled:>8.1f}%{old.complete!s:>10}  "
          f"{', '.join(sorted(cp.type for cp in old.critical_points))}")
    print(f"grid Newton baseline: {t_grid:.2f} CPU s, {len(free)} points in the free space "
          f"({len(base) - len(free)} more inside obstacles), {missed} of them missed by the "
          "certified enumeration")
    print(f"CPU per box (whole run / boxes): scale-free {1e3 * per_box_new:.2f} ms, grad U "
          f"{1e3 * per_box_old:.2f} ms, ratio {per_box_old / per_box_new:.1f}; the scale-free "
          "run includes the mpmath re-validation, both include the windings")
    return {"navigation_kappa10_s": round(t_cert, 3),
            "navigation_kappa10_wall_s": round(w_cert, 3),
            "navigation_kappa10_complete": rep.complete,
            "navigation_kappa10_types": types,
            "navigation_per_box_ratio": round(per_box_old / per_box_new, 2),
            "navigation_points_missed_vs_grid": missed,
            "navigation_grad_u_settled_share": round(old_settled, 4)}


def presets() -> dict:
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
    return {"per_goal_s_max": round(max(r[2] for r in rows), 4),
            "speedup_vs_grid_min": round(min(r[5] for r in rows), 3),
            "points_missed_vs_grid": int(sum(r[6] for r in rows))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=("presets", "navigation"))
    args = parser.parse_args()
    out: dict = {}
    if args.only != "navigation":
        out |= presets()
    if args.only != "presets":
        out |= navigation()
    print(json.dumps(out))


if __name__ == "__main__":
    main()
