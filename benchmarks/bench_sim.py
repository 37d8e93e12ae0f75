"""Benchmark of apfcheck.sim against baselines timed in the same run.

1. Throughput: B = 1000 scenarios x N = 5 robots, single integrator, no filter (the ``paper``
   preset with 1000 seeds), against two plain vectorised numpy steps over the same (B, N, 2)
   arrays: one hand-written with the paper's formulas (the faster, and the ratio reported),
   and one using the compiled SymPy joint gradient (``JointPotentialModel.numpy``).
2. One ``paper-code`` episode (unfiltered on both sides: the QP is the CBF subsystem's and
   would be identical in both) against a straightforward per-robot-loop implementation of the
   same step written below, which also serves as an independent cross-check of the outcome.

Run: ``.venv/bin/python benchmarks/bench_sim.py``.  The last line is one JSON object with
``batch_robot_steps_per_s`` and ``episode_speedup_vs_loop``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
from timing import medians

from apfcheck.potential import JointPotentialModel
from apfcheck.scenario import initial_positions, load_scenario
from apfcheck.sim import simulate, simulate_batch, with_overrides
from apfcheck.sim.state import random_draws

B, N = 1000, 5
BATCH_STEPS = 1000
NUMPY_STEPS = 100
REPEATS = 3


def _numpy_run(scenarios, steps, force):
    """Plain numpy over (B, N, 2): nearest-fire goals (dock when low), ``u = force(pos,
    goals)``, saturation, motion and battery decay, with no Python loop over robots."""
    s0 = scenarios[0]
    pos = np.stack([initial_positions(s) for s in scenarios])
    batt = np.array([s.robots.battery for s in scenarios], dtype=float)
    fires = np.array([f.center for f in s0.fires])
    dock = np.asarray(s0.dock.center)
    vmax, dt = s0.robots.max_speed, s0.sim.dt
    for _ in range(steps):
        d = np.linalg.norm(pos[:, :, None, :] - fires, axis=-1)
        goals = np.where((batt < s0.energy.low_threshold)[..., None], dock, fires[d.argmin(-1)])
        u = force(pos, goals)
        norm = np.linalg.norm(u, axis=-1, keepdims=True)
        u = np.where(norm > vmax, u * vmax / np.maximum(norm, 1e-300), u)
        pos = pos + dt * u
        batt = batt - s0.energy.decay_per_step
    return pos


def numpy_baseline(scenarios, steps):
    """The numpy step with the compiled SymPy joint gradient as the force."""
    grad = JointPotentialModel.from_scenario(scenarios[0]).numpy.gradient
    return _numpy_run(scenarios, steps, lambda pos, goals: -grad(pos, goals))


def numpy_step_baseline(scenarios, steps):
    """The numpy step with a hand-written force: attraction, tree and robot-pair repulsion
    (eq. 6-7, centre distances)."""
    s0 = scenarios[0]
    pot = s0.potential
    trees = np.array([t.center for t in s0.trees]).reshape(-1, 2)
    rho0, k_rep = pot.rho0, pot.k_rep
    self_pair = np.eye(s0.robots.count, dtype=bool)

    def repulsion(diff, rho):
        with np.errstate(divide="ignore", invalid="ignore"):
            mag = np.where(rho <= rho0, k_rep * (1 / rho - 1 / rho0) / rho**3, 0.0)
        return (mag[..., None] * diff).sum(axis=2)

    def force(pos, goals):
        u = -pot.k_att * (pos - goals)
        diff = pos[:, :, None, :] - trees
        u += repulsion(diff, np.linalg.norm(diff, axis=-1))
        if pot.robots_repel:
            diff = pos[:, :, None, :] - pos[:, None, :, :]
            rho = np.linalg.norm(diff, axis=-1)
            rho[:, self_pair] = np.inf
            u += repulsion(diff, rho)
        return u

    return _numpy_run(scenarios, steps, force)


def loop_episode(s):
    """A straightforward per-robot-loop paper-code episode, in the style of the script."""
    n = s.robots.count
    rob, pot = s.robots, s.potential
    x = initial_positions(s).copy()
    th, targets = random_draws(s)
    th = th.copy()
    batt = np.array(s.robots.battery, dtype=float)
    inten = np.array([f.intensity for f in s.fires], dtype=float)
    reps = [np.asarray(t.center) for t in s.trees]
    rho0s = [pot.rho0] * len(s.trees)
    if pot.fires_repel:
        for r0 in pot.fire_rho0:
            for f in s.fires:
                reps.append(np.asarray(f.center))
                rho0s.append(r0)
    dock = np.asarray(s.dock.center)
    lp = rob.projection_distance
    out_steps = [None] * len(s.fires)
    total = s.sim.startup_steps + s.sim.steps
    t = 0
    while t < total:
        startup = t < s.sim.startup_steps
        current = next((k for k in range(len(inten)) if inten[k] > s.fire.threshold), None)
        cps = [x[i] + lp * np.array([math.cos(th[i]), math.sin(th[i])]) for i in range(n)]
        for i in range(n):
            p = cps[i]
            if startup:
                # The Robotarium's si_position_controller: gain 1, norm 0.15, no field.
                force = targets[i] - p
                norm = np.linalg.norm(force)
                if norm > 0.15:
                    force = force * (0.15 / norm)
            elif batt[i] < s.energy.low_threshold:
                goal = dock
            elif current is None:
                continue
            else:
                goal = np.asarray(s.fires[current].center)
            if not startup:
                force = -pot.k_att * (p - goal)
                for c, r0 in zip(reps, rho0s, strict=True):
                    diff = p - c
                    rho = np.linalg.norm(diff)
                    if rho <= r0:
                        force = force + pot.k_rep * (1 / rho - 1 / r0) / rho**2 * diff / rho
            norm = np.linalg.norm(force)
            if norm > rob.max_speed:
                force = force / norm * rob.max_speed
            c, sn = math.cos(th[i]), math.sin(th[i])
            v = c * force[0] + sn * force[1]
            w = (1 / lp) * (-sn * force[0] + c * force[1])
            w = max(-rob.max_angular_speed, min(rob.max_angular_speed, w))
            # The Robotarium's step: to wheel speeds, capped, and back, every step.
            left = 1 / (2 * rob.wheel_radius) * (2 * v - rob.base_length * w)
            right = 1 / (2 * rob.wheel_radius) * (2 * v + rob.base_length * w)
            left = max(-rob.max_wheel_speed, min(rob.max_wheel_speed, left))
            right = max(-rob.max_wheel_speed, min(rob.max_wheel_speed, right))
            v = rob.wheel_radius / 2 * (left + right)
            w = rob.wheel_radius / rob.base_length * (right - left)
            x[i] = x[i] + s.sim.dt * np.array([c, sn]) * v
            th[i] = math.atan2(math.sin(th[i] + s.sim.dt * w), math.cos(th[i] + s.sim.dt * w))
        if not startup:
            # The scenario's scoring rules: zones and dock on the points before or after the
            # step, every fire or only the current one, recharge before or after the fires.
            if s.sim.zone_test == "post-step":
                cps = [x[i] + lp * np.array([math.cos(th[i]), math.sin(th[i])])
                       for i in range(n)]

            def recharge(i, cps=cps):
                if batt[i] < s.energy.low_threshold and np.linalg.norm(cps[i] - dock) <= \
                        s.dock.radius:
                    batt[i] = s.energy.recharge_to

            for i in range(n):
                batt[i] = max(batt[i] - s.energy.decay_per_step, 0.0)
                if s.energy.recharge_order == "before-fires":
                    recharge(i)
            if not (s.fire.pause_when_any_low and any(b < s.energy.low_threshold for b in batt)):
                for k, f in enumerate(s.fires):
                    if inten[k] <= s.fire.threshold:
                        continue
                    for i in range(n):
                        if np.linalg.norm(cps[i] - np.asarray(f.center)) <= f.radius:
                            inten[k] = max(inten[k] - s.fire.reduction_rate, 0.0)
                    if inten[k] <= s.fire.threshold:
                        out_steps[k] = t + 1
                    if s.fire.burn == "current":
                        break
            if s.energy.recharge_order == "after-fires":
                for i in range(n):
                    recharge(i)
        # The Robotarium checks, pair by pair.
        for i in range(n):
            for j in range(i + 1, n):
                qi = x[i] + s.checks.collision_point_offset * np.array([math.cos(th[i]),
                                                                         math.sin(th[i])])
                qj = x[j] + s.checks.collision_point_offset * np.array([math.cos(th[j]),
                                                                         math.sin(th[j])])
                np.linalg.norm(qi - qj)
        t += 1
        if s.sim.stop_when_fires_out and not startup and all(o is not None for o in out_steps):
            break
    return t, out_steps, x, th, batt


def main() -> None:
    paper = load_scenario("paper")
    batch = [with_overrides(paper, seed=k) for k in range(B)]
    simulate_batch(batch[:2], steps=5)  # compile outside the timings

    fast = medians(lambda: simulate_batch(batch, steps=BATCH_STEPS), REPEATS)
    t_fast = fast.wall
    robot_steps = sum(r.steps_run for r in fast.out) * N
    fast_rate = robot_steps / t_fast
    cpu_rate = robot_steps / fast.cpu
    # Steady state: the cost of the extra steps alone, without per-scenario setup.
    t_short = medians(lambda: simulate_batch(batch, steps=BATCH_STEPS // 10), REPEATS).wall
    steady_rate = B * N * (BATCH_STEPS - BATCH_STEPS // 10) / max(t_fast - t_short, 1e-9)
    t_hand = medians(lambda: numpy_step_baseline(batch, NUMPY_STEPS), REPEATS).wall
    hand_rate = B * N * NUMPY_STEPS / t_hand
    t_np = medians(lambda: numpy_baseline(batch, NUMPY_STEPS), REPEATS).wall
    np_rate = B * N * NUMPY_STEPS / t_np
    print(f"throughput B={B} N={N} single integrator, no filter ({BATCH_STEPS} steps, "
          f"end to end incl. setup):")
    print(f"  apfcheck.sim          median {t_fast:8.3f} s  {fast_rate / 1e6:8.2f} M robot-steps/s"
          f"  (target >= 8 M: {'met' if fast_rate >= 8e6 else 'MISSED'})")
    print(f"  apfcheck.sim          CPU    {robot_steps / cpu_rate:8.3f} s"
          f"  {cpu_rate / 1e6:8.2f} M robot-steps/s")
    print(f"  numpy, hand-written   median {t_hand:8.3f} s  {hand_rate / 1e6:8.2f} M robot-steps/s "
          f"({NUMPY_STEPS} steps)")
    print(f"  numpy, SymPy gradient median {t_np:8.3f} s  {np_rate / 1e6:8.2f} M robot-steps/s "
          f"({NUMPY_STEPS} steps)")
    print(f"  apfcheck.sim steady state (marginal steps, no setup) "
          f"{steady_rate / 1e6:8.2f} M robot-steps/s")
    print(f"  ratio to hand-written numpy: end to end {fast_rate / hand_rate:.1f}x, steady "
          f"state {steady_rate / hand_rate:.1f}x (to the SymPy-gradient numpy: "
          f"{fast_rate / np_rate:.1f}x)")

    code = load_scenario("paper-code")
    code_nf = dataclasses.replace(code, sim=dataclasses.replace(code.sim, filter="none"))
    simulate(code_nf, steps=5)
    timed = medians(lambda: simulate(code_nf, record=False), 5)
    t_ep, ep = timed.wall, timed.out
    timed = medians(lambda: loop_episode(code_nf), 1)
    t_loop, (loop_steps, loop_out, *_) = timed.wall, timed.out
    speedup = (t_loop / loop_steps) / (t_ep / ep.steps_run)
    print(f"paper-code episode, no filter ({ep.steps_run} steps):")
    print(f"  apfcheck.sim      median {t_ep * 1e3:9.2f} ms   fires out {list(ep.fires_out_step)}")
    print(f"  per-robot loop           {t_loop * 1e3:9.2f} ms   fires out {loop_out} "
          f"({loop_steps} steps)")
    print(f"  speedup per step {speedup:.1f}x  (target >= 30x: "
          f"{'met' if speedup >= 30 else 'MISSED'})")
    timed = medians(lambda: simulate(code, record=False), 1)
    t_filt, ep_f = timed.wall, timed.out
    print(f"paper-code episode with the robotarium filter: {t_filt:.2f} s "
          f"({ep_f.steps_run} steps, one QP per step)")

    # Memory in a fresh process, so earlier measurements do not count towards its peak.
    probe = ("import resource, time; from apfcheck.scenario import load_scenario; "
             "from apfcheck.sim import simulate_batch, with_overrides; "
             "p = load_scenario('paper'); t = time.perf_counter(); "
             f"simulate_batch([with_overrides(p, seed=k) for k in range({B})], record=False); "
             "print(time.perf_counter() - t, "
             "resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)")
    t_mem, rss = map(float, subprocess.run([sys.executable, "-c", probe], capture_output=True,
                                           text=True, check=True).stdout.split())
    print(f"B={B} x 3000 steps without traces (fresh process): {t_mem:.2f} s, "
          f"peak RSS {rss:.0f} MiB")
    print(json.dumps({"batch_robot_steps_per_s": round(fast_rate),
                      "batch_robot_steps_per_s_cpu": round(cpu_rate),
                      "steady_state_robot_steps_per_s": round(steady_rate),
                      "numpy_handwritten_robot_steps_per_s": round(hand_rate),
                      "numpy_sympy_gradient_robot_steps_per_s": round(np_rate),
                      "speedup_vs_handwritten_numpy": round(fast_rate / hand_rate, 1),
                      "episode_speedup_vs_loop": round(speedup, 1),
                      "episode_ms": round(t_ep * 1e3, 2), "loop_episode_ms": round(t_loop * 1e3, 1),
                      "filtered_episode_s": round(t_filt, 2), "peak_rss_mib": round(rss)}))


if __name__ == "__main__":
    main()
