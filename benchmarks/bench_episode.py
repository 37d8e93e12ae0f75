"""Benchmark: one filtered ``paper-code`` episode against the Robotarium simulator itself.

1. One ``paper-code`` episode with the Robotarium barrier certificate on the apfcheck engine
   (the certificate's QP solved exactly inside the compiled kernel) against the robotarium
   engine running the same scenario: rps's Robotarium, its cvxopt barrier every step, the
   script's own cost structure.  Both timed in this run, after a warm-up that pays numba's
   compilation; the apfcheck side is the median of several runs, the rps side of two.
2. B = 256 filtered ``paper-code`` episodes batched (the script's start with each coordinate
   moved by up to 1 cm, so the episodes differ), in robot-steps per second on one core.

Times are CPU seconds of this single-threaded process (time on one core; a shared machine's
load does not inflate them), medians of repeated runs; wall times are printed beside them.

Needs the ``[robotarium]`` extra for part 1.  Run: ``.venv/bin/python
benchmarks/bench_episode.py``.  The last line is one JSON object with
``episode_speedup_vs_rps`` (target >= 40), ``episode_s`` and
``batch_filtered_robot_steps_per_s`` (target >= 1e6, CPU; ``..._wall`` beside it).
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
from timing import medians

from apfcheck.scenario import load_scenario
from apfcheck.sim import simulate, simulate_batch
from apfcheck.sim.robotarium_engine import rps_available

B = 256
REPEATS = 7


def _jittered(s, k):
    rng = np.random.default_rng(k)
    pos = tuple((x + rng.uniform(-0.01, 0.01), y + rng.uniform(-0.01, 0.01))
                for x, y in s.robots.positions)
    return dataclasses.replace(s, robots=dataclasses.replace(s.robots, positions=pos))


def main() -> None:
    code = load_scenario("paper-code")
    simulate(code, steps=5, record=False)  # compile (cached on disk afterwards)
    timed = medians(lambda: simulate(code, record=False), REPEATS)
    t_ep, ep, w_ep = timed.cpu, timed.out, timed.wall
    print(f"apfcheck engine: paper-code episode with the robotarium filter {t_ep * 1e3:.1f} ms "
          f"CPU, {w_ep * 1e3:.1f} ms wall ({ep.steps_run} steps, fires out at "
          f"{list(ep.fires_out_step)})")
    speedup = None
    t_rps = None
    if rps_available():
        rps = medians(lambda: simulate(code, record=False, engine="robotarium"), 2)
        t_rps, rp = rps.cpu, rps.out
        speedup = t_rps / t_ep
        print(f"robotarium engine (rps + cvxopt): {t_rps:.2f} s CPU, {rps.wall:.2f} s wall "
              f"({rp.steps_run} steps, fires out at {list(rp.fires_out_step)})")
        print(f"  speedup {speedup:.1f}x (target >= 40x: {'met' if speedup >= 40 else 'MISSED'})")
    else:
        print("robotarium engine: rps not installed (pip install -e '.[robotarium]'); no ratio")
    batch = [_jittered(code, k) for k in range(B)]
    simulate_batch(batch[:2], steps=5)
    timed = medians(lambda: simulate_batch(batch, record=False), 1)
    t_b, rs, w_b = timed.cpu, timed.out, timed.wall
    robot_steps = sum(r.steps_run for r in rs) * code.robots.count
    rate = robot_steps / t_b
    print(f"B={B} filtered paper-code episodes: {t_b:.2f} s CPU ({w_b:.2f} s wall), "
          f"{robot_steps} robot-steps, "
          f"{rate / 1e6:.2f} M robot-steps/s (target >= 1 M: "
          f"{'met' if rate >= 1e6 else 'MISSED'})")
    print(json.dumps({"episode_speedup_vs_rps": None if speedup is None else round(speedup, 1),
                      "episode_s": round(t_ep, 4),
                      "rps_episode_s": None if t_rps is None else round(t_rps, 2),
                      "batch_filtered_robot_steps_per_s": round(rate),
                      "batch_filtered_robot_steps_per_s_wall": round(robot_steps / w_b),
                      "episode_wall_s": round(w_ep, 4), "batch_size": B}))


if __name__ == "__main__":
    main()
