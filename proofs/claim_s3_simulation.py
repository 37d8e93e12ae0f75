"""Section 3 (and §2.1.2, §1.7): what the simulations are said to show, checked by simulating.

Every verdict comes from running :mod:`apfcheck.sim` on the preset (and, for unfiltered presets,
a sweep of start seeds).  A REFUTED verdict carries a ``trajectory`` witness whose re-check
replays the scenario TOML with :func:`apfcheck.replay.reference_run`, a plain stepper written
from the paper's equations that shares no code with the simulator's kernels or generated force,
and re-measures the violation with plain numpy on that replay.

The closed loop at dt = 1 amplifies rounding: the reference stepper and the kernels agree to
about 1e-16 for the first few hundred steps of ``paper`` and then drift apart (a few 0.1 after
1500 steps), as any two correct implementations of a chattering Euler loop do.  A violation is
therefore re-measured within +-``Settings.replay_window`` steps of the witness step (same robots,
same kind of violation); the detail names the step found and how far the replay is from the finder's
state at the witness step.

A message quotes the violation as the independent replay measures it (gap, distance, barrier
value, step), never the finder's own number.  The witness records both (``finder_value``,
``finder_step``, ``replay_value``, ``replay_step``); where they differ by more than
REPLAY_TOLERANCE (or in the step) it is marked ``chaotic``, and the message and the re-check
say so with both values: the violation reproduces, its size does not.

Step numbers are trace indices (they include the start-up phase of ``paper-code``).

Theorem 2 is not applicable (:class:`~apfcheck.claims.PremiseFails`) on a scenario without
robot-robot repulsion: its premise is false there.  Where robots repel, its proof rests on
:mod:`apfcheck.sim.symbolic_command` (the kernel's command is -dJ/dq_i, each pair once, proved
symbolically) and :mod:`apfcheck.sim.goal_segments` (the exact J at each goal switch of the
scenario's own episode and the distance bound it gives); the paper's own step (rho_dot > 0
near contact) is false and is not used.

``cbf.sampled-safety`` (§2.6 in the simulated loop) runs one episode with the scenario's safety
filter, or with §2.6's linear CBF where the scenario runs none, and measures the filter's own
barrier at every step; its witness replays the same way, filter written into the TOML.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any, NamedTuple

import numpy as np

from apfcheck.claims import Corrected, PremiseFails, RecheckResult, Verdict, Witness, claim
from apfcheck.claims.evidence import EpisodeBudget, TrajectoryWitness
from apfcheck.errors import ApfcheckError
from apfcheck.replay import REPLAY_TOLERANCE, ReferenceTrace, Replayed, reference_run
from apfcheck.scenario import dumps_scenario, loads_scenario
from apfcheck.scenario.tracing import traced_cache
from apfcheck.sim import SimResult, simulate, simulate_batch, with_overrides
from apfcheck.sim.monitors import (
    arena_bounds,
    battery_never_zero,
    default_dock_window,
    fires_out_within,
    low_battery_reaches_dock,
    no_robot_overlap,
    no_tree_entry,
)

# The work budgets are Settings fields, read from ctx.settings: max_sweep_seeds (seeds swept
# for presets without a safety filter; filtered runs solve one QP per step, so only the
# preset's own seed is run for them), replay_window (steps either side of a witness step
# within which the reference replay must show the same violation, see the module docstring;
# the re-checks built by a claim carry it) and witness_tries (violating episodes tried, worst
# first, for one whose violation the independent replay reproduces).
#: The small-dt limit of Theorem 2 divides the preset's step by this factor (same duration).
SMALL_DT_FACTOR = 10
#: What the reference stepper is: its own restatement of the dynamics; it imports only the
#: scenario loader, whose data (listed positions, robots.headings, sim.startup_targets, e.g.
#: paper-code's seed-42 draw) it reads as the simulator does.
_REFERENCE = ("independent reference stepper (apfcheck.replay, shares no code with the "
              "simulator kernels; imports only the scenario loader, for the scenario's data "
              "and listed starts)")


def _method(window: int) -> str:
    return f"{_REFERENCE}, violation re-measured with numpy within +-{window} steps"


def _sweep_size(settings) -> int:
    return max(4, min(settings.max_sweep_seeds, settings.search_samples // 200))


@functools.lru_cache(maxsize=16)
def _episode(toml: str) -> SimResult:
    return simulate(loads_scenario(toml), record=False)


@functools.lru_cache(maxsize=8)
def _sweep(toml: str, n: int, first_seed: int) -> tuple[tuple[str, SimResult], ...]:
    base = loads_scenario(toml)
    scenarios = [with_overrides(base, seed=first_seed + k) for k in range(n)]
    scenarios = [dataclasses.replace(s, robots=dataclasses.replace(s.robots, positions=None))
                 for s in scenarios]
    results = simulate_batch(scenarios, record=False)
    return tuple((dumps_scenario(s), r) for s, r in zip(scenarios, results, strict=True))


def _runs(ctx) -> tuple[list[tuple[str, SimResult]], dict]:
    """The preset's own episode plus, when unfiltered, a seed sweep; and the search budget
    (an :class:`EpisodeBudget`'s JSON form)."""
    s = ctx.scenario
    toml = dumps_scenario(s)
    runs = [(toml, _episode(toml))]
    seeds: tuple = (s.sim.seed,)
    if s.sim.filter == "none" and s.robots.positions is None:
        n = _sweep_size(ctx.settings)
        first = ctx.settings.seed % 100_000
        runs += list(_sweep(toml, n, first))
        seeds += (f"{first}..{first + n - 1}",)
    return runs, EpisodeBudget(len(runs), seeds, s.sim.steps, s.sim.startup_steps,
                               s.sim.filter).to_json_dict()


def _worst(runs, monitor):
    """``(toml, result)`` of the run whose monitor margin is smallest."""
    return min(((toml, monitor(r)) for toml, r in runs), key=lambda x: x[1].margin)


def _trace(s, *, steps: int | None = None, allocation: str | None = None) -> ReferenceTrace:
    """A replay of ``s`` for a re-check, ``steps`` counted with the start-up phase.

    The reference stepper, except for a scenario whose ``sim.engine`` is ``"robotarium"``
    (the second re-check of :func:`_also_on_robotarium`): that one is replayed by the
    Robotarium simulator itself, so the second re-check really runs on rps."""
    if s.sim.engine != "robotarium":
        return reference_run(s, steps=steps, allocation=allocation)
    if allocation is not None and allocation != s.sim.allocation:
        s = loads_scenario(dumps_scenario(dataclasses.replace(
            s, sim=dataclasses.replace(s.sim, allocation=allocation))))
    main = None if steps is None else max(int(steps) - s.sim.startup_steps, 1)
    r = simulate(s, steps=main, record=True)
    return ReferenceTrace(positions=r.positions, control_points=r.control_points,
                          headings=r.headings, battery=r.battery, intensity=r.fire_intensity,
                          targets=r.targets, modes=r.mode)


@functools.lru_cache(maxsize=8)
def _reference(toml: str, steps: int | None):
    s = loads_scenario(toml)
    if s.sim.engine == "robotarium" or (steps is not None and int(steps) < 1):
        return _trace(s, steps=steps)
    # One whole replay per scenario text, cut to each length asked for: the re-checks of
    # several witnesses (and the idle-rule replay) of one run share it.
    return _whole_reference(toml).prefix(steps)


@functools.lru_cache(maxsize=16)
def _whole_reference(toml: str):
    return _trace(loads_scenario(toml))


def _replay(w: Witness, window: int, *, upto: int | None = None):
    """The reference replay of the witness's scenario, up to step ``upto`` (default: to the
    end of the ``window`` steps after the witness step)."""
    end = w.data["step"] + window + 1 if upto is None else upto
    s = loads_scenario(w.data["scenario_toml"])
    total = s.sim.startup_steps + s.sim.steps
    return _reference(w.data["scenario_toml"], None if end >= total else int(end))


def _window(w: Witness, tr, window: int) -> range:
    t = w.data["step"]
    return range(max(0, t - window), min(tr.steps_run, t + window) + 1)


def _drift(w: Witness, tr) -> str:
    """How far the replay is from the finder's recorded state at the witness step."""
    t, found = w.data["step"], w.data.get("finder_positions")
    if found is None or t > tr.steps_run:
        return ""
    d = float(np.max(np.abs(tr.positions[t] - np.asarray(found))))
    return f"; replay vs finder positions at step {t}: max |difference| {d:.2g}"


def _result(ok: bool, detail: str, window: int) -> RecheckResult:
    return RecheckResult(bool(ok), _method(window), detail, shares_code_with_finder=False)


def _chaotic(w: Witness, rep: Replayed) -> bool:
    """Finder and replay disagree beyond REPLAY_TOLERANCE (value, relative to max(1, |value|))
    or on the step: the closed loop has amplified rounding into a different trajectory."""
    return not rep.agrees_with(w.data.get("finder_value"), w.data.get("finder_step"))


def _chaos_words(w: Witness, rep: Replayed) -> str:
    fv, fs = w.data.get("finder_value"), w.data.get("finder_step")
    found = (f"{fv:.6g} at step {fs}" if fv is not None else f"step {fs}")
    again = (f"{rep.value:.6g} at step {rep.step}" if rep.value is not None
             else f"step {rep.step}")
    differ = []
    if fv is not None and rep.value is not None and abs(rep.value - fv) > REPLAY_TOLERANCE * \
            max(1.0, abs(fv)):
        differ.append(f"values {abs(rep.value - fv):.2g} apart, beyond the tolerance "
                      f"{REPLAY_TOLERANCE:g}")
    if fs is not None and rep.step is not None and int(fs) != int(rep.step):
        differ.append(f"steps {abs(int(rep.step) - int(fs))} apart")
    what = " and ".join(w for w, d in (("its size", "values"), ("its step", "steps"))
                        if any(x.startswith(d) for x in differ))
    return (f"chaotic witness: the finder's run measures {found}, the independent replay "
            f"{again} ({'; '.join(differ)}): the violation reproduces, {what} do"
            f"{'es' if ' and ' not in what else ''} not")


def _replay_check(measure, window: int):
    """The re-check of a witness whose violation ``measure(w, window) -> Replayed``
    re-measures within ``window`` steps of the witness step: it confirms the violation on the
    replay and, where the finder's value is recorded and the replay's differs from it, says
    the witness is chaotic rather than simply confirmed."""
    def recheck(w: Witness) -> RecheckResult:
        rep = measure(w, window)
        detail = rep.detail
        if rep.ok and _chaotic(w, rep):
            detail = f"{_chaos_words(w, rep)}; {detail}"
        return _result(rep.ok, detail, window)
    return recheck


def _replayed_witness(toml: str, step: int, robots, measure, *, window: int, finder=None,
                      finder_value: float | None = None, **extra) -> tuple[Witness, Replayed]:
    """A trajectory witness re-measured by ``measure`` on the independent replay within
    ``window`` steps (``Settings.replay_window``), and that replay's measurement: what the
    claim's message quotes.  The witness records both the finder's and the replay's value and
    step, and ``chaotic`` when they differ."""
    check = _replay_check(measure, window)
    found = _trajectory(toml, step, robots, finder, extra).found(finder_value)
    probe = Witness("trajectory", found)
    rep = measure(probe, window)
    data = found.replayed(value=rep.value, step=rep.step, tolerance=REPLAY_TOLERANCE,
                          chaotic=bool(rep.ok and _chaotic(probe, rep)))
    return Witness("trajectory", data, recheck=_also_on_robotarium(check)), rep


def _quote(w: Witness, rep: Replayed, fmt: str = ".4g") -> tuple[str, int]:
    """The value and step a message quotes: the independent replay's when it shows the
    violation, else the finder's (the runner's re-check then fails the witness)."""
    if rep.ok and rep.value is not None:
        return f"{rep.value:{fmt}}", int(rep.step)
    fv = w.data.get("finder_value")
    return ("" if fv is None else f"{fv:{fmt}}"), int(w.data["step"] if rep.step is None or
                                                    not rep.ok else rep.step)


def _chaos_note(w: Witness, rep: Replayed) -> str:
    return f" [{_chaos_words(w, rep)}]" if w.data.get("chaotic") else ""


def _trajectory(toml: str, step: int, robots, finder, extra) -> TrajectoryWitness:
    """The trajectory witness at ``step``, with the finder's positions there when its run
    recorded them."""
    positions = None
    if finder is not None and finder.positions is not None and step < finder.positions.shape[0]:
        positions = finder.positions[step].tolist()
    return TrajectoryWitness(toml, int(step), tuple(int(r) for r in robots), extra=extra,
                             finder_positions=positions)


def _witness(toml: str, step: int, robots, recheck, *, finder=None, **extra) -> Witness:
    return Witness("trajectory", _trajectory(toml, step, robots, finder, extra),
                   recheck=_also_on_robotarium(recheck))


def _also_on_robotarium(recheck):
    """``recheck``, then (where the [robotarium] extra is installed and the witness's scenario
    runs there) the same re-check on the witness replayed by the Robotarium simulator itself:
    a second, independent integrator.  Both must confirm."""
    from apfcheck.sim.robotarium_engine import runs_on_robotarium

    def both(w: Witness) -> RecheckResult:
        first = recheck(w)
        s = loads_scenario(w.data["scenario_toml"])
        if not runs_on_robotarium(s):
            return first
        on_rps = with_overrides(s, engine="robotarium")
        second = recheck(Witness(w.kind, {**w.data, "scenario_toml": dumps_scenario(on_rps)}))
        # The rps replay integrates the motion and solves the barrier in rps, but its
        # main-loop APF input and bookkeeping are the simulator's: it is a second integrator,
        # not an independent re-check, so the independence flag is the first re-check's.
        return RecheckResult(first.ok and second.ok,
                             f"{first.method}; then the same on a replay by the Robotarium "
                             "simulator (rps): rps moves the robots and solves its own "
                             "barrier QP, the main-loop APF input is apfcheck's",
                             f"{first.detail}; on rps: {second.detail}",
                             shares_code_with_finder=first.shares_code_with_finder)

    return both


def _recorded(toml: str) -> SimResult:
    """The finder's run of a witness scenario, with traces (for ``finder_positions``)."""
    return simulate(loads_scenario(toml), record=True)


def _fixed_toml(toml: str) -> str:
    """The scenario with its sampled starts written out, so the file replays on its own."""
    from apfcheck.scenario import initial_positions

    s = loads_scenario(toml)
    if s.robots.positions is not None:
        return toml
    starts = tuple(tuple(float(v) for v in p) for p in initial_positions(s))
    return dumps_scenario(dataclasses.replace(s, robots=dataclasses.replace(s.robots,
                                                                            positions=starts)))


def _idle_reading(toml: str, violated) -> dict:
    """What the idle rule drives: replay the witness scenario with the reference stepper under
    the other reading of ``sim.idle`` and say whether the violation persists.

    ``violated(trace, scenario)`` tells whether a reference trace shows the violation."""
    s = loads_scenario(toml)
    own = s.sim.idle
    other = "avoid" if own == "stop" else "stop"
    tr_own = _reference(toml, None)
    tr_other = reference_run(s, idle=other)
    out_steps = [int(np.argmax(tr_own.intensity[:, f] <= s.fire.threshold))
                 if np.any(tr_own.intensity[:, f] <= s.fire.threshold) else None
                 for f in range(len(s.fires))]
    last_out = max(out_steps) if out_steps and None not in out_steps else None
    own_v, other_v = bool(violated(tr_own, s)), bool(violated(tr_other, s))
    return {"assumption": "sim.idle", "reading": own, "violated": own_v,
            "other_reading": other, "violated_under_other_reading": other_v,
            "drives_verdict": own_v and not other_v, "last_fire_out_step": last_out,
            "steps_after_last_fire_out": (tr_own.steps_run - last_out) if last_out else None,
            "method": "reference stepper (apfcheck.replay) under both readings"}


def _idle_note(reading: dict) -> str:
    if not reading["drives_verdict"]:
        return ""
    return (f" [driven by the idle rule sim.idle = '{reading['reading']}' (idle robots get "
            f"u = 0 and react to nothing; {reading['steps_after_last_fire_out']} steps run "
            f"after the last fire is out): with '{reading['other_reading']}' the violation does "
            "not occur]")


def _depleted_in(tr, s) -> bool:
    return bool(np.any(tr.battery <= 0.0))


def _tree_entry_in(tr, s) -> bool:
    return any(np.any(np.hypot(*(tr.positions - np.asarray(t.center)).transpose(2, 0, 1))
                      < t.radius + s.robots.radius) for t in s.trees)


def _unreturned_in(k: int):
    def check(tr, s) -> bool:
        low = s.energy.low_threshold
        b = tr.battery
        for i in range(b.shape[1]):
            for t in np.flatnonzero((b[1:, i] < low) & (b[:-1, i] >= low)) + 1:
                end = min(t + k, tr.steps_run)
                if end - t >= k and not np.any(np.diff(b[t: end + 1, i]) > 0):
                    return True
        return False
    return check


def _small_dt(s, *, keep_filter: bool = False):
    """The scenario with dt / SMALL_DT_FACTOR over the same duration (filter dropped unless
    ``keep_filter``: a QP per step at 10x the steps would not fit a claim's time budget).

    Per-step rates (battery decay, obstacle and extinguish costs, fire reduction) are divided
    by the same factor, so batteries and fires evolve the same per unit of time."""
    f = SMALL_DT_FACTOR
    e, fr = s.energy, s.fire
    return dataclasses.replace(
        s,
        sim=dataclasses.replace(s.sim, dt=s.sim.dt / f, steps=s.sim.steps * f,
                                startup_steps=s.sim.startup_steps * f,
                                filter=s.sim.filter if keep_filter else "none"),
        energy=dataclasses.replace(e, decay_per_step=e.decay_per_step / f,
                                   obstacle_cost=e.obstacle_cost / f,
                                   extinguish_cost=e.extinguish_cost / f),
        fire=dataclasses.replace(fr, reduction_rate=fr.reduction_rate / f))


# --------------------------------------------------------------------------------------------
# Theorem 2


def _measure_overlap(w: Witness, window: int) -> Replayed:
    tr = _replay(w, window)
    i, j = w.data["robots"]
    contact = 2 * loads_scenario(w.data["scenario_toml"]).robots.radius
    win = _window(w, tr, window)
    d = [float(np.hypot(*(tr.positions[t, i] - tr.positions[t, j]))) for t in win]
    k = int(np.argmin(d))
    return Replayed(d[k] < contact, d[k], win[k],
                    f"||p_{i} - p_{j}|| = {d[k]:.6g} at step {win[k]} vs contact "
                    f"{contact:g}{_drift(w, tr)}")


def _overlap_verdict(runs, budget, what: str, window: int) -> Verdict:
    toml, m = _worst(runs, no_robot_overlap)
    if not m.holds:
        ftoml = _fixed_toml(toml)
        w, rep = _replayed_witness(ftoml, m.step, m.robots, _measure_overlap, window=window,
                                   finder=_recorded(ftoml),
                                   finder_value=float(m.detail["min_distance"]))
        value, step = _quote(w, rep)
        return Verdict.refuted(
            f"{what}: robot bodies overlap (centre distance {value} < 2r on the independent "
            f"replay) at step {step}, robots {m.robots[0] + 1} and {m.robots[1] + 1}"
            f"{_chaos_note(w, rep)}", w,
            evidence={"min_margin": m.margin, "search_budget": budget})
    return Verdict.not_refuted(
        f"{what}: no body overlap; the closest pair stayed {m.margin:.4g} above contact",
        budget=budget, evidence={"min_margin": m.margin if math.isfinite(m.margin) else None})


#: Small-dt episodes behind the sampled-data sub-result of Theorem 2 (seeds from the preset's).
SMALL_DT_EPISODES = 3


@functools.lru_cache(maxsize=4)
def _recorded_episode(toml: str) -> SimResult:
    """The preset's own episode with traces (the goal switches of Theorem 2's segments)."""
    return simulate(loads_scenario(toml), record=True)


def _command_identity(s) -> dict:
    """The decisive step, proved symbolically: the kernel's command of every robot is
    -dJ/dq_i for the joint potential J with each pair once (see
    :func:`apfcheck.sim.symbolic_command.command_is_minus_gradient`)."""
    from apfcheck.potential import JointPotentialModel
    from apfcheck.sim.symbolic_command import command_is_minus_gradient, simulator_command

    joint = JointPotentialModel.from_scenario(s)
    ident = command_is_minus_gradient(simulator_command(s), joint.expr)
    return {"holds": ident.holds,
            "statement": "u_i = -dJ/dq_i for every robot i, J = sum_i (attraction_i + static "
                         "terms_i) + sum_{i<j} pair_ij, each pair once",
            "command": "the expressions the kernel's force code is printed from "
                       "(apfcheck.sim.codegen.generic_terms), assembled as the kernel does: "
                       "attraction, every static repeller, every other robot j != i once, "
                       "each switched on rho <= rho0",
            "method": "terms grouped by the condition that switches them; each group's "
                      "difference reduces to 0 identically (square roots as symbols bound by "
                      "their radicands), for symbolic positions and goals, no probe points",
            "robots": s.robots.count, "branches": len(ident.branches),
            "branches_proved": sum(b.holds for b in ident.branches),
            "failures": ident.describe_failures() or None}


def _far_point(s) -> tuple:
    """A grid point of the arena (step 1/20, 1/10 inside its edges) farthest from every static
    repeller's reach."""
    import sympy as sp

    from apfcheck.potential import static_repellers

    xmin, xmax, ymin, ymax = (b + m for b, m in zip(s.arena.bounds, (0.1, -0.1, 0.1, -0.1),
                                                     strict=True))
    reps = static_repellers(s)
    best, where = -1.0, (0.0, 0.0)
    for gx in np.arange(math.ceil(xmin * 20), math.floor(xmax * 20) + 1) / 20:
        for gy in np.arange(math.ceil(ymin * 20), math.floor(ymax * 20) + 1) / 20:
            d = min((math.hypot(gx - r.center[0], gy - r.center[1]) - r.offset - r.rho0
                     for r in reps), default=math.inf)
            if d > best:
                best, where = d, (gx, gy)
    return tuple(sp.Rational(round(v * 20), 20) for v in where), best


def _rho_dot_counterexample(s) -> dict | None:
    """Eq. (9) near contact, on the simulator's own command: three robots in a line, robot 3
    closer to robot 1 than robot 2 is, push robot 1 toward robot 2, so rho_12 shrinks although
    rho_12 -> 0 (exact value at rho_12 = 1/100, and the limit along the line).  None where the
    arena has no room for the line clear of the static repellers."""
    import sympy as sp

    from apfcheck.potential.symbolic import exact
    from apfcheck.sim.symbolic_command import simulator_command

    if s.robots.count < 3:
        return None
    # rho is the centre distance minus the pair offset (two radii in surface mode).
    off = 2 * exact(s.robots.radius) if s.potential.distance == "surface" else sp.Integer(0)
    eps_w = sp.Rational(1, 100)
    (px, py), clearance = _far_point(s)
    # Every pair's rho (eps, eps/2, off + 3 eps/2) grows with eps: all within rho0 at eps_w
    # means all within it for 0 < eps <= eps_w; the clearance keeps every static term off.
    if clearance <= float(off + 2 * eps_w) or off + 3 * eps_w / 2 > exact(s.potential.rho0):
        return None
    cmd = simulator_command(s, n_robots=3)
    eps = sp.Symbol("epsilon", positive=True)
    q, g = cmd.positions, cmd.goals
    where = {q[0]: px, q[1]: py, q[2]: px + off + eps, q[3]: py, q[4]: px - off - eps / 2,
             q[5]: py}
    where |= {v: (px if k % 2 == 0 else py) for k, v in enumerate(g)}
    at_w = {k: v.subs(eps, eps_w) for k, v in where.items()}

    def inner(i):
        return -sp.Add(*(t.value[0] for t in cmd.terms[i]
                         if bool(t.condition.xreplace(at_w)))).xreplace(where)

    rho_dot = sp.simplify(inner(1) - inner(0))  # (q2 - q1)/|q2 - q1| . (u2 - u1), along x
    value = rho_dot.subs(eps, eps_w)
    return {"configuration": "robots 3, 1, 2 on a line with rho_13 = eps/2 and rho_12 = eps "
                             f"(x direction) around p = ({px}, {py}), clear of every static "
                             "repeller, goals at p",
            "rho_12": str(eps_w), "rho_12_dot": float(value),
            "rho_12_dot_exact": str(value),
            "limit_eps_to_0": str(sp.limit(rho_dot, eps, 0, "+"))}


def _segment_rows(s, toml: str) -> list[dict]:
    """The preset's episode cut at its goal switches: J(t_k+) exact, the bound it gives, and
    whether that keeps the bodies apart."""
    import sympy as sp

    from apfcheck.potential.symbolic import exact
    from apfcheck.sim.goal_segments import GoalSegment, goal_segments, segment_energy

    r = _recorded_episode(toml)
    k, rho0 = exact(s.potential.k_rep), exact(s.potential.rho0)
    two_r = 2 * exact(s.robots.radius)
    offset = two_r if s.potential.distance == "surface" else sp.Integer(0)
    rows, previous = [], None
    for seg in goal_segments(r):
        pts = r.control_points[seg.start]
        j_exact = segment_energy(s, pts, seg)
        j_num = sp.N(j_exact, 30)
        # A robot on a pole (a tree centre, another robot) gives J = zoo: no bound, and the
        # proof stops there.
        j_val = float(j_num) if j_num.is_finite else None
        jump = None
        if previous is not None and j_val is not None:
            before = sp.N(segment_energy(s, pts, GoalSegment(seg.start, seg.start,
                                                             previous.roles, previous.goals)), 30)
            jump = float(j_num - before) if before.is_finite else None
        moving = seg.moving
        bound = None
        if moving and j_val is not None:
            b = 1 / (1 / rho0 + sp.sqrt(2 * j_exact / k))
            bound = float(sp.N(offset + b, 30))
        still = [i for i in range(len(seg.roles)) if i not in moving]
        held = min((float(np.hypot(*(pts[i] - pts[j]))) for a, i in enumerate(still)
                    for j in still[a + 1:]), default=None)
        apart = ((bound is None or bound >= float(two_r))
                 and (held is None or held >= float(two_r)) and j_val is not None)
        rows.append({"start_step": seg.start, "end_step": seg.end,
                     "goals": [list(gl) if gl is not None else role
                               for gl, role in zip(seg.goals, seg.roles, strict=True)],
                     "J_at_start": j_val, "J_jump_at_switch": jump,
                     "pair_distance_bound": bound, "held_still_min_distance": held,
                     "bodies_apart": bool(apart)})
        previous = seg
    return rows


def _segment_words(rows: list[dict], two_r: float) -> str:
    kept = [r for r in rows if r["bodies_apart"]]
    lost = [r for r in rows if not r["bodies_apart"]]

    def why(r):
        if r["pair_distance_bound"] is not None and r["pair_distance_bound"] < two_r:
            return f"{r['start_step']} (bound {r['pair_distance_bound']:.4g})"
        return (f"{r['start_step']} (two held-still robots {r['held_still_min_distance']:.4g} "
                "apart throughout)")
    text = (f"along the scenario's own episode ({len(rows)} segments between goal switches) the "
            f"bound keeps the bodies apart (>= 2r = {two_r:g}) on {len(kept)}")
    if lost:
        text += f", not on the segments starting at steps {', '.join(why(r) for r in lost)}"
    return text


def _thm2_proof(s) -> Verdict:
    """Point-collision form under the flow of the simulator's own command (computed argument).

    (a) the simulator's command is -dJ/dq_i for one joint potential J, each pair once
        (symbolic identity on the kernel's expressions, branch by branch);
    (b) J is C^1 (the pair term and its slope vanish at rho0), so along the flow between goal
        switches dJ/dt = -sum_i s_i ||dJ/dq_i||^2 <= 0 (s_i in (0, 1] the speed clip; a
        held-still robot adds 0);
    (c) the pair term k/2 (1/rho - 1/rho0)^2 -> +inf as rho -> 0+ (SymPy limit);
    (d) J(t_k+) is finite at each goal switch of the preset's episode (exact evaluation), so
        every pair stays >= 1/(1/rho0 + sqrt(2 J(t_k+)/k_rep)) apart on segment k.
    The paper's own step (rho_dot > 0 near contact) is not used: it is false.
    """
    import sympy as sp

    from apfcheck.potential.symbolic import exact, repulsive_term

    pot = s.potential
    toml = dumps_scenario(s)
    r = sp.Symbol("rho", positive=True)
    k, rho0 = exact(pot.k_rep), exact(pot.rho0)
    two_r = 2 * s.robots.radius
    inside = repulsive_term(r, k_rep=k, rho0=rho0).args[0][0]
    lim = sp.limit(inside, r, 0, "+")
    c1 = inside.subs(r, rho0) == 0 and sp.diff(inside, r).subs(r, rho0) == 0
    khatib = pot.repulsive == "khatib"
    identity = _command_identity(s) if khatib else {"holds": False}
    rows = _segment_rows(s, toml) if khatib else []
    finite = bool(rows) and all(row["J_at_start"] is not None for row in rows)
    rho_dot = _rho_dot_counterexample(s) if khatib else None
    tree_contact = [float(sp.N(repulsive_term(exact(t.radius) + exact(s.robots.radius),
                                              k_rep=k, rho0=rho0), 20)) for t in s.trees]
    paper_step = ("invalid: eq. (9) mixes the whole field at q_i and q_j, and a large pair "
                  "force does not by itself make rho_dot > 0 (other pairs, trees and the "
                  "attraction enter too); the verdict rests on the energy/level-set argument "
                  "instead (J non-increasing, pair term -> +inf at contact)")
    evidence = {
        "basis": "symbolic identity (the simulator's command is -dJ/dq_i, each pair once), "
                 "symbolic limit, exact evaluation of J at every goal switch (SymPy)",
        "command_identity": identity,
        "pair_term_limit_at_contact": str(lim), "pair_term_C1_at_rho0": bool(c1),
        "argument": "energy/level set: between goal switches dJ/dt = -sum_i s_i ||dJ/dq_i||^2 "
                    "<= 0 (s_i in (0, 1] the per-robot speed clip, 0 for a held-still robot), "
                    "every term of J is >= 0, so each pair term stays <= J(t_k+) and rho_ij >= "
                    "1/(1/rho0 + sqrt(2 J(t_k+)/k_rep)) until the next switch",
        "segments": rows,
        "segment_columns": "start_step, end_step: trace indices of the segment's first state "
                           "and of the next switch; goals: each robot's goal, or 'still' / "
                           "'repel' (idle under sim.idle = 'avoid'); J_at_start: J(t_k+), exact, "
                           "to 30 digits; J_jump_at_switch: J(t_k+) - J(t_k-) at the same state; "
                           "pair_distance_bound: lower bound on the centre distance of every "
                           "pair with a moving robot; held_still_min_distance: the closest "
                           "pair of held-still robots (constant); bodies_apart: both >= 2r",
        "segments_bodies_apart": sum(row["bodies_apart"] for row in rows),
        "body_contact_distance": two_r,
        "segment_states": "the simulated episode's state at each switch (Euler steps at the "
                          "preset's dt) with the new goals; the bound is that of the "
                          "continuous flow started there (at a large dt the Euler states chatter "
                          "near a goal, so J(t_k+) depends on the step the switch falls on). J "
                          "keeps only the terms that move (a held-still robot's own terms and "
                          "held-still pairs are constant)",
        "paper_step_rho_dot": paper_step,
        "rho_dot_counterexample": rho_dot,
        "tree_entry": ("tree bodies can be entered: the tree term's pole sits at the tree "
                       "centre (potential.distance = 'center'), not at its surface, where it "
                       f"is finite ({', '.join(f'{v:.4g}' for v in tree_contact)} at body "
                       "contact), so a finite J keeps a robot off the centre only"
                       if pot.distance == "center" else
                       "the tree term's pole sits at body contact (potential.distance = "
                       "'surface'), so a finite J keeps robots out of tree bodies"),
        "scope": "the APF law q_i' = -s_i dJ/dq_i with goals held between switches; a safety "
                 "filter or unicycle dynamics of the scenario is not part of this flow. At a "
                 "switch the positions are distinct, so the new J is finite and the argument "
                 "restarts: no finite sequence of switches gives a point collision"}
    if lim is sp.oo and c1 and identity["holds"] and finite:
        body = _segment_words(rows, two_r)
        witness = (f" (three robots in a line: rho_dot = {rho_dot['rho_12_dot']:.4g} at rho = "
                   f"{rho_dot['rho_12']}, -> {rho_dot['limit_eps_to_0']} as rho -> 0)"
                   if rho_dot else "")
        return Verdict.proved(
            "point-collision form, continuous time: the simulator's command is -dJ/dq_i for "
            "one joint potential J with each robot pair once (symbolic identity, "
            f"{identity['branches']} branches), so J does not increase between goal switches "
            "while the pair term -> +inf at rho = 0, and every pair keeps rho_ij >= 1/(1/rho0 "
            f"+ sqrt(2 J(t_k+)/k_rep)); {body}. "
            + ("Tree bodies can be entered (the tree poles sit at the centres). "
               if pot.distance == "center" else "")
            + f"The paper's own step (rho_dot > 0 near contact) is invalid{witness}; this "
            "verdict rests on the energy/level-set argument instead",
            evidence=evidence)
    why = ("the per-segment bound inverts eq. (6)'s pair term; potential.repulsive = "
           f"{pot.repulsive!r} has another" if not khatib else
           f"the simulator's command is not -dJ/dq_i: {identity['failures']}"
           if not identity["holds"] else
           f"limit {lim}, C1 {c1}, J finite at every switch: {finite}")
    return Verdict.inconclusive("the computed argument for the point-collision form did not "
                                f"go through: {why}", reason=why, evidence=evidence)


def _sampled_data(ctx) -> Corrected:
    """The sampled-data sub-result: the preset's own step over every episode of the sweep, and
    dt / SMALL_DT_FACTOR over SMALL_DT_EPISODES seeds (margins in the evidence)."""
    s = ctx.scenario
    runs, budget = _runs(ctx)
    verdict = _overlap_verdict(runs, budget, f"sampled data, the preset's own step "
                               f"(dt={s.sim.dt:g}, filter {s.sim.filter}), {len(runs)} episodes",
                               ctx.settings.replay_window)
    small = _small_dt(s)
    seeds = [small.sim.seed + k for k in range(SMALL_DT_EPISODES)]
    scen = [with_overrides(small, seed=k) for k in seeds]
    results = simulate_batch(scen, record=False)
    margins = [no_robot_overlap(r).margin for r in results]
    small_ev = {"dt": small.sim.dt, "seeds": seeds, "filter": "none",
                "min_margin_per_episode": [m if math.isfinite(m) else None for m in margins],
                "overlap_in_episodes": sum(1 for m in margins if m < 0)}
    statement = (f"Sampled-data sub-result (Euler steps, not the theorem's continuous flow): "
                 f"robot bodies never overlap at the preset's dt = {s.sim.dt:g} "
                 f"({len(runs)} episodes); dt / {SMALL_DT_FACTOR} over {SMALL_DT_EPISODES} "
                 f"seeds in the evidence.")
    ev = {**verdict.evidence, "small_dt": small_ev}
    if verdict.witness is not None:
        return Corrected(statement, Verdict.refuted(verdict.message, verdict.witness,
                                                    evidence=ev))
    return Corrected(statement, Verdict.not_refuted(verdict.message,
                                                    budget=ev.pop("search_budget"),
                                                    evidence=ev))


@claim(
    id="thm2.collision-avoidance",
    source="§2.1.2 Theorem 2, eq. (6)-(9)",
    statement=("Robots with distinct initial positions under the APF law with inverse-square "
               "robot-robot repulsion never collide."),
    needs=("robots>=2",),
)
def check_collision_avoidance(ctx):
    s = ctx.scenario
    if not s.potential.robots_repel:
        return _thm2_premise_fails(ctx)
    # The theorem is about the continuous flow q' = -grad U, proved here (point collisions);
    # the Euler runs at the preset's dt are a labelled sampled-data sub-result.
    head = _thm2_proof(s)
    kwargs = {"evidence": {**head.evidence, "premise": "robots repel each other (eq. 6)",
                           "time": "continuous"},
              "corrected": _sampled_data(ctx)}
    if head.status.value == "PROVED":
        return Verdict.proved(head.message, **kwargs)
    return Verdict.inconclusive(head.message, reason=head.evidence.get("reason", ""), **kwargs)


#: The premise of Theorem 2 that a scenario without robot-robot repulsion lacks.
THM2_PREMISE = "robots repel each other with the inverse-square pair term of eq. (6)-(7)"


def _thm2_premise_fails(ctx) -> PremiseFails:
    """Theorem 2 on a scenario whose potential has no robot-robot term: not applicable.

    A run of such a flow that brings two robots into contact shows nothing about the theorem
    (it shows that the premise matters).  What keeps the bodies apart there, if anything, is
    the scenario's own loop: its episodes are measured for the record, with its safety filter,
    and the missing term itself is a row of ``paper-vs-code``."""
    s = ctx.scenario
    runs, budget = _runs(ctx)
    _, m = _worst(runs, no_robot_overlap)
    margin = m.margin if math.isfinite(m.margin) else None
    many = len(runs) > 1
    said = (f"its own episode{'s' * many} (filter {s.sim.filter}, dt = {s.sim.dt:g}) "
            f"keep{'s' * (not many)} the closest pair {m.margin:.4g} above body contact"
            if m.holds and margin is not None else
            f"in its own episodes (filter {s.sim.filter}) robot bodies do overlap (centre "
            f"distance {m.detail.get('min_distance', float('nan')):.4g} < 2r)"
            if not m.holds else "its own episodes never bring two robots near each other")
    return PremiseFails(
        THM2_PREMISE,
        "this scenario's potential has no robot-robot repulsion (potential.robots_repel = "
        f"false), so Theorem 2 says nothing about it; {said}"
        + (", the separation its safety filter provides, not the field"
           if s.sim.filter != "none" and m.holds else ""),
        evidence={"potential.robots_repel": False, "filter": s.sim.filter,
                  "own_episodes": {"holds": bool(m.holds), "min_margin_above_contact": margin,
                                   "body_contact_distance": 2 * s.robots.radius,
                                   "search_budget": budget}})


# --------------------------------------------------------------------------------------------
# §2.6 in the simulated loop


#: A barrier value counts as negative below -H_TOLERANCE (length^2): the filter QP is solved to
#: about 1e-9, and at alpha dt = 1 a pair brought exactly to d_min ends at h = 0 up to rounding
#: (e.g. -5e-18), which neither a violation nor a replay can tell from 0.
H_TOLERANCE = 1e-9


def _barrier_of(s, filt: str) -> tuple[str, float, str]:
    """The barrier of filter ``filt`` on scenario ``s``: the points it constrains
    (``"positions"`` or ``"control_points"`` of a trace), its distance, and both in words.

    The linear form keeps robot centres ``cbf.d_min`` apart; the Robotarium certificate keeps
    control points (the projection points of unicycles) its safety radius apart."""
    if filt == "robotarium":
        from apfcheck.cbf import ROBOTARIUM_SAFETY_RADIUS

        return ("control_points", ROBOTARIUM_SAFETY_RADIUS,
                f"control points, Robotarium safety radius {ROBOTARIUM_SAFETY_RADIUS:g}")
    said = "cbf.d_min" if s.cbf.d_min is not None else "two robot radii, cbf.d_min unset"
    return "positions", s.cbf_d_min, f"robot centres, d_min = {s.cbf_d_min:g} ({said})"


def _pair_barriers(points: np.ndarray, d_min: float):
    """``h[t, k] = ||p_i - p_j||^2 - d_min^2`` at every trace row ``t`` for every pair
    ``k = (i[k], j[k])``, and the index arrays ``i``, ``j``."""
    i, j = np.triu_indices(points.shape[1], 1)
    d = points[:, i] - points[:, j]
    return (d ** 2).sum(-1) - d_min ** 2, i, j


@traced_cache(maxsize=8)  # lru_cache that keeps the scenario keys read (sensitivity pass)
def filtered_episode(s, filt: str) -> SimResult:
    """The scenario's own episode with safety filter ``filt`` in the loop, recorded.

    Shared with the episode evidence of ``cbf.forward-invariance``, so the two claims run one
    filtered episode per scenario (and per reading of the sensitivity pass) between them."""
    return simulate(s, filter=filt, record=True)


def _measure_sampled_barrier(w: Witness, window: int) -> Replayed:
    s = loads_scenario(w.data["scenario_toml"])
    if s.sim.filter == "none" or w.data.get("filter") != s.sim.filter:
        return Replayed(False, None, None, f"the witness names filter {w.data.get('filter')!r}, "
                        f"its scenario runs {s.sim.filter!r}")
    key, d_min, what = _barrier_of(s, s.sim.filter)
    if w.data.get("d_min") != d_min or w.data.get("barrier_points") != key:
        return Replayed(False, None, None, f"the witness names barrier "
                        f"{w.data.get('barrier_points')} with d_min {w.data.get('d_min')}, the "
                        f"scenario's filter uses {what}")
    tr = _replay(w, window)
    i, j = w.data["robots"]
    pts = getattr(tr, key)
    # Only steps after the replay itself first has every pair at h >= 0 count (starts inside
    # d_min are no violation of forward invariance).
    n = pts.shape[1]
    safe = [t for t in range(tr.steps_run + 1)
            if all(float(np.sum((pts[t, a] - pts[t, b]) ** 2)) - d_min ** 2 >= -H_TOLERANCE
                   for a in range(n) for b in range(a + 1, n))]
    if not safe:
        return Replayed(False, None, None, f"the replay never has every pair at h >= 0 ({what})")
    win = [t for t in _window(w, tr, window) if t > safe[0]]
    if not win:
        return Replayed(False, None, None, f"no step of the window around {w.data['step']} "
                        f"comes after the replay enters the safe set (step {safe[0]})")
    h = [float(np.sum((pts[t, i] - pts[t, j]) ** 2)) - d_min ** 2 for t in win]
    k = int(np.argmin(h))
    return Replayed(h[k] < -H_TOLERANCE, h[k], win[k],
                    f"h = ||p_{i} - p_{j}||^2 - d_min^2 = {h[k]:.6g} (< -{H_TOLERANCE:g} "
                    f"needed) at step {win[k]}, after every pair had h >= 0 at step {safe[0]} "
                    f"({what}, filter {s.sim.filter}){_drift(w, tr)}")


def _sampled_corrected(s, a: float) -> Corrected:
    """The symbolic sampled-data condition of the linear form (:func:`sampled_condition`)."""
    from apfcheck.cbf.sampled import sampled_condition

    sc = sampled_condition()
    side = "holds" if a <= 1 else "fails"
    if s.cbf.variant == "per-robot":
        # Each robot of a pair takes the whole margin alpha h, so the pair closes at a = 2 alpha dt.
        statement = (f"For Euler-sampled single integrators and the linear form posed as "
                     f"§2.6's per-robot QPs, h_(k+1) >= 0 for every input the constraints admit "
                     f"iff 2 alpha * dt <= 1 (here 2 alpha * dt = {a:g}: the condition {side}); "
                     f"for a = 2 alpha dt > 1 states with h / ||d||^2 < 4 (a - 1) / a^2 admit a "
                     "violating input.")
    else:
        statement = (f"For Euler-sampled single integrators and the linear form, h_(k+1) >= 0 "
                     f"for every input the constraint admits iff alpha * dt <= 1 (here alpha * "
                     f"dt = {a:g}: the condition {side}); for alpha * dt > 1 states with h / "
                     f"||d||^2 < 4 (a - 1) / a^2 admit a violating input.")
    if not (sc.safe_for_a_le_1 and sc.unsafe_for_a_gt_1):
        return Corrected(statement, Verdict.inconclusive(
            "a symbolic step of the sampled-data condition did not reduce as expected",
            reason=f"sampled={sc}"))
    return Corrected(statement, Verdict.proved(
        f"SymPy: min h_(k+1) over admissible inputs is {sc.worst_case}, >= 0 for every h >= 0 "
        f"when a = alpha dt <= 1, < 0 for h / ||d||^2 < {sc.threshold} when a > 1",
        evidence={"worst_case_h_next": str(sc.worst_case), "threshold": str(sc.threshold),
                  "alpha_dt": a}))


def _cubic_corrected(s, dt: float) -> Corrected:
    """The Robotarium certificate's one-step condition: its row is the linear row with
    alpha = gamma h_k^2 at that state, so single integrators are safe while gamma dt h_k^2 <= 1."""
    from apfcheck.cbf import ROBOTARIUM_GAMMA
    from apfcheck.cbf.sampled import sampled_condition

    statement = (f"For Euler-sampled single integrators under the Robotarium certificate "
                 f"(gamma = {ROBOTARIUM_GAMMA:g}, dt = {dt:g}), h_(k+1) >= 0 for every input "
                 "it admits at every state with gamma dt h_k^2 <= 1 (the linear condition with "
                 "a = gamma dt h_k^2).")
    if s.robots.dynamics == "unicycle":
        return Corrected(statement, Verdict.inconclusive(
            "this scenario moves unicycles: the mapping to (v, w), the |w| clip and the wheel "
            "cap act after the filter, and no sampled-data condition is derived for them",
            reason="the single-integrator condition does not cover the unicycle loop"))
    sc = sampled_condition()
    if not sc.safe_for_a_le_1:
        return Corrected(statement, Verdict.inconclusive(
            "the symbolic sampled-data condition did not reduce as expected",
            reason=f"sampled={sc}"))
    return Corrected(statement, Verdict.proved(
        "gamma h^3 = (gamma h^2) h: at each state the row is the linear one with a = gamma dt "
        f"h_k^2, and SymPy's worst case {sc.worst_case} is >= 0 for a <= 1"))


@claim(
    id="cbf.sampled-safety",
    source="§2.6 barrier constraint, in the simulated loop (Euler steps of dt)",
    statement=("With the §2.6 CBF filter in the loop, the simulated system (Euler steps of the "
               "scenario's dt) keeps every pair's barrier h = ||p_i - p_j||^2 - d_min^2 >= 0 "
               "at every step."),
    needs=("robots>=2",),
)
def check_sampled_safety(ctx):
    s = ctx.scenario
    # An unfiltered scenario gets the paper's §2.6 linear CBF put in the loop (sim.filter =
    # "cbf", the scenario's cbf.alpha and cbf.d_min); a filtered one runs its own filter.
    filt = "cbf" if s.sim.filter == "none" else s.sim.filter
    if s.robots.dynamics == "unicycle" and filt != "robotarium":
        return Verdict.inconclusive(
            f"the sampled loop of unicycles is checked with the Robotarium certificate only; "
            f"this scenario would run filter {filt!r} on unicycles",
            reason=f"no sampled-data model for unicycles with filter {filt!r} (the linear "
                   "form constrains single-integrator velocities)")
    r = filtered_episode(s, filt)
    key, d_min, what = _barrier_of(s, filt)
    h, ii, jj = _pair_barriers(getattr(r, key), d_min)
    dt = s.sim.dt
    if filt == "robotarium":
        from apfcheck.cbf import ROBOTARIUM_GAMMA

        gains = {"gamma": ROBOTARIUM_GAMMA, "gamma_dt": ROBOTARIUM_GAMMA * dt}
        form = f"Robotarium certificate gamma h^3, gamma = {ROBOTARIUM_GAMMA:g}"
    else:
        # §2.6's per-robot QP lets each robot of a pair use the whole margin alpha h, so the
        # pair may close at twice the joint rate: the sampled condition is on 2 alpha dt.
        share = 2.0 if s.cbf.variant == "per-robot" else 1.0
        gains = {"alpha": s.cbf.alpha, "alpha_dt": s.cbf.alpha * dt, "qp": s.cbf.variant,
                 "pair_rate_alpha_dt": share * s.cbf.alpha * dt}
        form = (f"linear form alpha h, alpha * dt = {s.cbf.alpha * dt:g}, "
                f"{s.cbf.variant} QP")
    # Forward invariance starts where the system is first in the safe set (all h >= 0): the
    # start itself, or, when a scenario starts some pair inside d_min, the first step after.
    inside = np.flatnonzero(h.min(axis=1) >= -H_TOLERANCE)
    t0 = int(inside[0]) if inside.size else 0
    checked = h[t0:]
    where = divmod(int(np.argmin(checked)), h.shape[1])
    where = (where[0] + t0, where[1])
    bad_rows = np.flatnonzero(checked.min(axis=1) < -H_TOLERANCE) + t0 if inside.size else ()
    evidence = {"filter": filt,
                "filter_origin": ("the scenario's own" if filt == s.sim.filter else
                                  "added: the scenario runs unfiltered, so §2.6's linear CBF is "
                                  "put in the loop"),
                "barrier": f"h = ||p_i - p_j||^2 - d_min^2 on {what}",
                "dt": dt, **gains, "d_min": d_min, "min_h": float(checked.min()),
                "min_h_step": where[0], "min_h_robots": [int(ii[where[1]]) + 1,
                                                         int(jj[where[1]]) + 1],
                "violating_steps": len(bad_rows), "checked_from_step": t0,
                "filter_events": len(r.events_of("filter"))}
    if filt != s.sim.filter:
        evidence["choices"] = {"sim.filter": f"the claim runs {filt!r} in the loop (the "
                                             f"scenario's own is {s.sim.filter!r})"}
    budget = {"episodes": 1, "steps": int(r.steps_run), "startup_steps": s.sim.startup_steps,
              "seed": s.sim.seed, "filter": filt, "dt": dt, **gains, "d_min": d_min,
              "negative_below": -H_TOLERANCE, "checked_steps": f"{t0 + 1}..{h.shape[0] - 1}"}
    late = ""
    if h[0].min() < -H_TOLERANCE:
        k = int(np.argmin(h[0]))
        evidence["start_min_h"] = float(h[0, k])
        late = f"; the starts have h = {h[0, k]:.4g} < 0 (robots {ii[k] + 1} and {jj[k] + 1})"
        if not inside.size:
            return Verdict.inconclusive(
                f"the system never enters the safe set (all h >= 0; {what}){late} and no step "
                "has every pair at h >= 0: there is no safe set to keep it in",
                reason="premise h >= 0 never holds in the episode", evidence=evidence)
        late += f", so the check runs from step {t0}, when every pair first had h >= 0"
    if len(bad_rows):
        t = int(bad_rows[0])
        k = int(np.argmin(h[t]))
        i, j = int(ii[k]), int(jj[k])
        corrected = (_sampled_corrected(s, gains["pair_rate_alpha_dt"]) if filt == "cbf"
                     else _cubic_corrected(s, dt))
        # The filter written into the file and the starts fixed: the witness replays alone.
        toml = _fixed_toml(dumps_scenario(with_overrides(s, filter=filt)))
        w, rep = _replayed_witness(toml, t, (i, j), _measure_sampled_barrier, finder=r,
                                   window=ctx.settings.replay_window,
                                   finder_value=float(h[t, k]), h=float(h[t, k]),
                                   d_min=d_min, barrier_points=key, filter=filt)
        value, step = _quote(w, rep)
        return Verdict.refuted(
            f"with the {filt} filter ({form}, dt = {dt:g}) robots {i + 1} and {j + 1} come "
            f"closer than allowed at step {step}: h = {value} < 0 on the independent replay "
            f"({what}); in the finder's run {len(bad_rows)} of {h.shape[0] - 1 - t0} steps end "
            f"with some h < 0, the smallest {checked.min():.4g}{late}{_chaos_note(w, rep)}",
            w, evidence={**evidence, "first_violation_step": t, "search_budget": budget},
            corrected=corrected)
    return Verdict.not_refuted(
        f"with the {filt} filter ({form}, dt = {dt:g}) every pair kept h >= 0 (to "
        f"{H_TOLERANCE:g}, the QP accuracy) over {h.shape[0] - 1 - t0} steps ({what}); the "
        f"smallest h was {checked.min():.4g} at step {where[0]} (robots {ii[where[1]] + 1} and "
        f"{jj[where[1]] + 1}){late}", budget=budget, evidence=evidence)


# --------------------------------------------------------------------------------------------
# Energy


def _measure_depleted(w: Witness, window: int) -> Replayed:
    s = loads_scenario(w.data["scenario_toml"])
    tr = _replay(w, window)
    (i,) = w.data["robots"]
    flat = [t for t in _window(w, tr, window) if tr.battery[t, i] <= 0.0]
    if not flat:
        return Replayed(False, None, None, f"robot {i + 1}'s battery stays above 0 near step "
                        f"{w.data['step']} in the reference replay")
    t = flat[0]
    # Between the low crossing and step t the control point never came within the dock radius.
    low = np.flatnonzero(tr.battery[: t + 1, i] < s.energy.low_threshold)
    first_low = int(low[0]) if low.size else t
    dock_d = np.hypot(*(tr.control_points[first_low: t + 1, i] - np.asarray(s.dock.center)).T)
    ok = bool(np.all(dock_d > s.dock.radius))
    return Replayed(ok, None, t, f"battery of robot {i + 1} is 0 at step {t}; closest approach "
                    f"to the dock after going low (step {first_low}) = {float(dock_d.min()):.4g}"
                    f" > {s.dock.radius:g}{_drift(w, tr)}")


@claim(
    id="energy.never-depleted",
    source="§1.7, §2.4 eq. (27)",
    statement=("Robots return to the charging station when E(t) < low_battery_threshold and are "
               "recharged there, so no battery is ever depleted."),
)
def check_never_depleted(ctx):
    runs, budget = _runs(ctx)
    found = _measured(runs, battery_never_zero)
    _, m = found[0]
    if not m.holds:
        window = ctx.settings.replay_window
        hit = _witnessed(ctx, runs, budget, found, lambda t, mm: _replayed_witness(
            t, mm.step, mm.robots, _measure_depleted, window=window, finder=_recorded(t)),
            "a battery at 0", _depleted_in)
        if isinstance(hit, Verdict):
            return hit
        return Verdict.refuted(
            f"robot {hit.measure.robots[0] + 1} runs flat (battery 0) at step {hit.step} on the "
            f"independent replay: it went low but never reached the dock{hit.notes}",
            hit.witness,
            evidence={"search_budget": budget, "idle_rule": hit.idle,
                      "depletions": _depletions(runs),
                      "corrected_omitted": ("with flat decay a robot is depleted exactly "
                                            "low_threshold / decay steps after going low unless "
                                            "recharged: eq. (26) restated, for every scenario")})
    return Verdict.not_refuted(f"no battery reached 0; the lowest level was {m.margin:.4g}",
                               budget=budget, evidence={"min_battery": m.margin})


def _depletions(runs) -> list[dict]:
    """Every depletion of the runs with the robot's last low crossing before it and whether it
    was recharged in between.  (No corrected statement is built from these: with flat decay a
    robot is depleted exactly low_threshold / decay steps after going low, which restates
    eq. (26) for every scenario.)"""
    rows = []
    for toml, r in runs:
        lows = r.events_of("low_battery")
        for dep in r.events_of("depleted"):
            i = dep.robots
            before = [x.step for x in lows if x.robots == i and x.step <= dep.step]
            recharged = [x.step for x in r.events_of("recharge")
                         if x.robots == i and before and before[-1] <= x.step <= dep.step]
            rows.append({"seed": loads_scenario(toml).sim.seed, "robot": i[0],
                         "low_step": before[-1] if before else None, "depleted_step": dep.step,
                         "recharged_between": bool(recharged)})
    return rows


# --------------------------------------------------------------------------------------------
# Section 3 outcomes


def _recheck_burning(w: Witness, window: int) -> RecheckResult:
    s = loads_scenario(w.data["scenario_toml"])
    tr = _replay(w, window, upto=s.sim.startup_steps + s.sim.steps)
    burning = np.flatnonzero(tr.intensity[-1] > s.fire.threshold)
    d = np.hypot(*(tr.control_points[:, :, None, :]
                   - np.array([f.center for f in s.fires])[None, None]).transpose(3, 0, 1, 2))
    ok = burning.size > 0 and tr.steps_run >= s.sim.startup_steps + s.sim.steps
    return _result(ok, f"fires {[int(k) + 1 for k in burning]} still burn after "
                   f"{tr.steps_run} reference steps; closest robot approach to them "
                   f"{[round(float(d[:, :, k].min()), 4) for k in burning]}", window)


def _forest_exits(r: SimResult) -> tuple[dict, str]:
    """Whether the robots of run ``r`` left the forest (``arena.bounds``, §1.4's [-1, 1]^2 in
    the presets), as evidence and as a clause for the message."""
    m = arena_bounds(r)
    bounds = list(r.scenario.arena.bounds)
    out = {"arena_bounds": bounds, "left_forest": not m.holds,
           "deepest_exit": max(0.0, -m.margin), "deepest_exit_step": m.step,
           "deepest_exit_robot": m.robots[0] + 1 if m.robots else None,
           "checks_bounds": list(r.scenario.checks.bounds)}
    if m.holds:
        return out, f"; no robot left the forest {bounds}"
    start = ", where it starts" if m.step == 0 else ""
    return out, (f"; robots left the forest {bounds} (robot {m.robots[0] + 1} by up to "
                 f"{-m.margin:.3g} at step {m.step}{start})")


@claim(
    id="sim.fires-extinguished",
    source="§3 Simulation Outputs",
    statement="Fires were extinguished sequentially within the simulation's step budget.",
    needs=("fires",),
)
def check_fires_extinguished(ctx):
    runs, budget = _runs(ctx)
    toml, m = _worst(runs, fires_out_within)
    exits, said = _forest_exits(runs[0][1])
    if not m.holds:
        return Verdict.refuted(
            f"fires {[k + 1 for k in m.detail['burning']]} still burn after the "
            f"{m.detail['budget']}-step budget{said}",
            _witness(_fixed_toml(toml), m.step, (), functools.partial(
                _recheck_burning, window=ctx.settings.replay_window)),
            evidence={"search_budget": budget, "forest_exits": exits})
    own = runs[0][1]
    order = sorted(range(len(own.fires_out_step)), key=lambda k: own.fires_out_step[k])
    return Verdict.not_refuted(
        f"every fire went out in every episode; in the scenario's own run at steps "
        f"{list(own.fires_out_step)} (order {[k + 1 for k in order]}){said}", budget=budget,
        evidence={"fires_out_step": list(own.fires_out_step),
                  "order": [k + 1 for k in order], "steps_to_spare": m.margin,
                  "forest_exits": exits})


def _measure_tree(w: Witness, window: int) -> Replayed:
    s = loads_scenario(w.data["scenario_toml"])
    tr = _replay(w, window)
    (i,) = w.data["robots"]
    tree = s.trees[w.data["tree"]]
    win = _window(w, tr, window)
    gaps = [float(np.hypot(*(tr.positions[t, i] - np.asarray(tree.center))))
            - tree.radius - s.robots.radius for t in win]
    k = int(np.argmin(gaps))
    return Replayed(gaps[k] < 0, gaps[k], win[k],
                    f"robot {i + 1}'s body gap to tree {w.data['tree'] + 1} is {gaps[k]:.4g} < 0 "
                    f"at step {win[k]}{_drift(w, tr)}")


def _tree_witness(toml: str, m, window: int) -> tuple[Witness, Replayed]:
    return _replayed_witness(toml, m.step, m.robots, _measure_tree, window=window,
                             tree=m.detail["tree"], finder=_recorded(toml),
                             finder_value=float(m.margin))


def _measured(runs, monitor) -> list[tuple[str, Any]]:
    """``(toml, measurement)`` of every run, smallest margin first (the first is
    :func:`_worst`'s), so that a claim measures each run once."""
    return sorted(((toml, monitor(r)) for toml, r in runs), key=lambda x: x[1].margin)


def _violations(found) -> list[tuple[str, Any]]:
    """The measurements of :func:`_measured` whose monitor fails, worst margin first."""
    return [x for x in found if not x[1].holds]


def _first_reproduced(bad, witness_of, *, tries: int
                      ) -> tuple[str, Any, Witness, Replayed] | None:
    """The worst of the first ``tries`` (``Settings.witness_tries``) violating episodes whose
    violation the independent replay reproduces (``witness_of(toml, m) -> (witness,
    replay)``), or None.

    In a chaotic closed loop the finder's worst episode may not replay: rounding sends the
    reference stepper down another path.  The next episodes are then tried, and a witness
    is kept only where the replay itself shows the violation."""
    for toml, m in bad[:tries]:
        ftoml = _fixed_toml(toml)
        w, rep = witness_of(ftoml, m)
        if rep.ok:
            return ftoml, m, w, rep
    return None


def _unreproduced(bad, runs, budget, what: str, *, tries: int, window: int,
                  **kwargs) -> Verdict:
    """INCONCLUSIVE: the simulator's episodes violate, the independent replay reproduces none
    of the ``tries`` tried ones within ``window`` steps, so there is no re-checkable witness
    (and no grounds to say it holds).  The reason names both budgets."""
    tried = min(len(bad), tries)
    return Verdict.inconclusive(
        f"the simulator shows {what} in {len(bad)} of {len(runs)} episodes, but the "
        f"independent replay reproduces {'it' if tried == 1 else f'none of the {tried} worst'} "
        f"within +-{window} steps (the closed loop is chaotic there), so no witness "
        "can be re-checked",
        reason=(f"violations found but not reproducible on the independent replay (witness "
                f"budget witness_tries={tries} exhausted: {tried} tried, each within "
                f"replay_window={window} steps)"),
        evidence={"search_budget": budget, "violating_episodes": len(bad),
                  "witness_tries": tried,
                  "finder_margins": [float(m.margin) for _, m in bad[:tried]]}, **kwargs)


class _Hit(NamedTuple):
    """A reproduced violation: the finder's episode, its measurement, the witness, the
    independent replay and the idle-rule reading (:func:`_idle_reading`).

    A NamedTuple, not a dataclass: the tests load this file by path, without registering it
    in ``sys.modules``, which a dataclass with string annotations needs.
    """

    toml: str
    measure: Any
    witness: Witness
    replay: Replayed
    idle: dict

    @property
    def step(self) -> int:
        """The step a message quotes (:func:`_quote`)."""
        return _quote(self.witness, self.replay)[1]

    @property
    def notes(self) -> str:
        """What a message appends: the chaos and idle-rule notes."""
        return _chaos_note(self.witness, self.replay) + _idle_note(self.idle)


def _witnessed(ctx, runs, budget, found, witness_of, what: str, violated, **kwargs):
    """The first reproduced witness among the violations in ``found`` (see
    :func:`_first_reproduced`) as a :class:`_Hit`; or, when the replay reproduces none, the
    INCONCLUSIVE verdict of :func:`_unreproduced` (``kwargs`` go to it).
    ``violated(trace, scenario)`` tells whether a replay under another idle rule still shows
    the violation."""
    bad = _violations(found)
    window, tries = ctx.settings.replay_window, ctx.settings.witness_tries
    hit = _first_reproduced(bad, witness_of, tries=tries)
    if hit is None:
        return _unreproduced(bad, runs, budget, what, tries=tries, window=window, **kwargs)
    ftoml, m, w, rep = hit
    return _Hit(ftoml, m, w, rep, _idle_reading(ftoml, violated))


def _tree_verdict(toml: str, m, window: int, idle: dict | None = None, found=None,
                  **kwargs) -> Verdict:
    """REFUTED by a tree entry, quoting the independent replay's gap and step."""
    w, rep = found if found is not None else _tree_witness(toml, m, window)
    value, step = _quote(w, rep)
    prefix = kwargs.pop("prefix", "")
    return Verdict.refuted(
        f"{prefix}robot {m.robots[0] + 1}'s body enters tree {m.detail['tree'] + 1} (gap {value} "
        f"on the independent replay) at step {step}{_chaos_note(w, rep)}"
        f"{_idle_note(idle) if idle else ''}", w, **kwargs)


@claim(
    id="sim.no-tree-collisions",
    source="§3 Simulation Outputs",
    statement="The robots avoided collisions with trees.",
    needs=("trees",),
)
def check_no_tree_collisions(ctx):
    runs, budget = _runs(ctx)
    found = _measured(runs, no_tree_entry)
    _, m = found[0]
    if not m.holds:
        window, corrected = ctx.settings.replay_window, _tree_small_dt(ctx)
        hit = _witnessed(ctx, runs, budget, found,
                         lambda toml, m: _tree_witness(toml, m, window),
                         "a robot body entering a tree", _tree_entry_in, corrected=corrected)
        if isinstance(hit, Verdict):
            return hit
        return _tree_verdict(hit.toml, hit.measure, window, hit.idle,
                             found=(hit.witness, hit.replay),
                             evidence={"search_budget": budget, "idle_rule": hit.idle,
                                       "violating_episodes": len(_violations(found))},
                             corrected=corrected)
    # A gap of exactly 0 is contact without entry: say so rather than "never touched".
    said = "no robot body touched a tree" if m.margin > 0 else (
        "no robot body entered a tree, but one touched a tree (gap 0)")
    return Verdict.not_refuted(f"{said}; the smallest gap was {m.margin:.4g}", budget=budget,
                               evidence={"min_gap": m.margin if math.isfinite(m.margin) else None})


def _tree_small_dt(ctx) -> Corrected:
    small = _small_dt(ctx.scenario)
    toml = _fixed_toml(dumps_scenario(small))
    m = no_tree_entry(_episode(toml))
    statement = (f"With a step {SMALL_DT_FACTOR}x smaller (dt = {small.sim.dt:g}, same "
                 "duration and per-time rates, no filter), no robot body enters a tree: the "
                 "discrete step, not the field, lets robots jump into trees.")
    budget = {"episodes": 1, "dt": small.sim.dt, "steps": small.sim.steps}
    if m.holds:
        return Corrected(statement, Verdict.not_refuted(
            f"no tree entry at dt = {small.sim.dt:g}; smallest gap {m.margin:.4g}",
            budget=budget))
    window = ctx.settings.replay_window
    found = _tree_witness(toml, m, window)
    if not found[1].ok:
        return Corrected(statement, _unreproduced([(toml, m)], [toml], budget,
                                                  "a robot body entering a tree", tries=1,
                                                  window=window))
    return Corrected(statement, _tree_verdict(toml, m, window, found=found,
                                              prefix=f"even at dt = {small.sim.dt:g} ",
                                              evidence={"search_budget": budget}))


def _measure_no_return(w: Witness, window: int) -> Replayed:
    s = loads_scenario(w.data["scenario_toml"])
    (i,) = w.data["robots"]
    k = w.data["within"]
    tr = _replay(w, window, upto=w.data["step"] + window + k + 1)
    b = tr.battery[:, i]
    low = s.energy.low_threshold
    crossings = [t for t in _window(w, tr, window) if b[t] < low and (t == 0 or b[t - 1] >= low)]
    for t in crossings:
        end = min(t + k, tr.steps_run)
        if end - t >= k and not np.any(np.diff(b[t: end + 1]) > 0):
            return Replayed(True, None, t, f"robot {i + 1} went low at step {t} and its battery "
                            f"did not rise in the next {end - t} steps (deadline {k})"
                            f"{_drift(w, tr)}")
    return Replayed(False, None, None, f"robot {i + 1}: no low crossing near step "
                    f"{w.data['step']} that stays un-recharged for {k} steps (crossings at "
                    f"{crossings})")


@claim(
    id="sim.return-to-charge",
    source="§3 Simulation Outputs, §1.7",
    statement=("Robots returned to the charging station (and recharged) when their battery "
               "dropped below 25%."),
)
def check_return_to_charge(ctx):
    runs, budget = _runs(ctx)
    k = default_dock_window(runs[0][1])
    def monitor(r):
        return low_battery_reaches_dock(r, within=k)

    found = _measured(runs, monitor)
    _, m = found[0]
    budget = {**budget, "within_steps": k}
    lows = sum(len(r.events_of("low_battery")) for _, r in runs)
    if not m.holds:
        window, corrected = ctx.settings.replay_window, _return_small_dt(ctx)
        hit = _witnessed(ctx, runs, budget, found,
                         lambda t, mm: _no_return_witness(t, mm, k, window),
                         f"a low robot not recharged within {k} steps", _unreturned_in(k),
                         corrected=corrected)
        if isinstance(hit, Verdict):
            return hit
        return Verdict.refuted(
            f"robot {hit.measure.robots[0] + 1} went low at step {hit.step} on the independent "
            f"replay and was not recharged within {k} steps (the time to cross the arena "
            f"diagonal twice at full speed){hit.notes}", hit.witness,
            evidence={"search_budget": budget, "low_battery_events": lows,
                      "idle_rule": hit.idle}, corrected=corrected)
    if lows == 0:
        return Verdict.not_refuted("no robot went low in the runs, so the rule was never "
                                   "exercised", budget=budget)
    return Verdict.not_refuted(f"all {lows} low-battery crossings were recharged within {k} "
                               f"steps (worst margin {m.margin:g} steps)", budget=budget)


def _no_return_witness(toml: str, m, k: int, window: int) -> tuple[Witness, Replayed]:
    return _replayed_witness(toml, m.step, m.robots, _measure_no_return, within=k,
                             window=window, finder=_recorded(toml))


def _return_small_dt(ctx) -> Corrected:
    small = _small_dt(ctx.scenario)
    toml = _fixed_toml(dumps_scenario(small))
    r = _episode(toml)
    k = default_dock_window(r)
    m = low_battery_reaches_dock(r, within=k)
    statement = (f"With a step {SMALL_DT_FACTOR}x smaller (dt = {small.sim.dt:g}, same "
                 f"duration and per-time rates, no filter), every low robot is recharged "
                 f"within {k} steps.")
    budget = {"episodes": 1, "dt": small.sim.dt, "steps": small.sim.steps, "within_steps": k}
    if m.holds:
        return Corrected(statement, Verdict.not_refuted(
            f"{len(r.events_of('low_battery'))} low crossings, all recharged in time",
            budget=budget))
    window = ctx.settings.replay_window
    w, rep = _no_return_witness(toml, m, k, window)
    if not rep.ok:
        return Corrected(statement, _unreproduced([(toml, m)], [(toml, r)], budget,
                                                  f"a low robot not recharged within {k} steps",
                                                  tries=1, window=window))
    _, step = _quote(w, rep)
    return Corrected(statement, Verdict.refuted(
        f"even at dt = {small.sim.dt:g} robot {m.robots[0] + 1} goes low at step {step} on the "
        f"independent replay and is not recharged within {k} steps{_chaos_note(w, rep)}", w,
        evidence={"search_budget": budget}))


def _rule_targets(s, cps, battery) -> list[int]:
    """The allocation rule recomputed independently: the first burning fire (fixed-order), the
    nearest fire (nearest) or a brute-force minimum of the documented nearest-energy cost over
    all balanced assignments."""
    import itertools

    fires = np.array([f.center for f in s.fires])
    low = s.energy.low_threshold
    avail = [i for i in range(len(cps)) if battery[i] >= low and battery[i] > 0]
    out = [-1] * len(cps)
    if s.sim.allocation == "fixed-order":
        for i in avail:
            out[i] = 0
        return out
    if s.sim.allocation == "nearest":
        for i in avail:
            out[i] = int(np.argmin([math.dist(cps[i], f) for f in fires]))
        return out
    cap = math.ceil(len(avail) / len(fires))
    best, best_cost = None, math.inf
    for choice in itertools.product(range(len(fires)), repeat=len(avail)):
        if max(choice.count(f) for f in range(len(fires))) > cap:
            continue
        cost = sum(math.dist(cps[i], fires[f]) * s.energy.recharge_to / battery[i]
                   for i, f in zip(avail, choice, strict=True))
        if cost < best_cost - 1e-12:
            best, best_cost = choice, cost
    for i, f in zip(avail, best, strict=True):
        out[i] = f
    return out


def _first_reached(tr, s, t0: int) -> tuple[list[int], list[int], list[int]]:
    """Per robot: nearest fire at the main-loop start, first fire whose radius its control
    point enters after t0 (-1: none), and the step it does."""
    fires = np.array([f.center for f in s.fires])
    radius = np.array([f.radius for f in s.fires])
    cps = tr.control_points
    nearest = np.hypot(*(cps[t0][:, None, :] - fires[None]).transpose(2, 0, 1)).argmin(axis=1)
    first, when = [], []
    for i in range(cps.shape[1]):
        d = np.hypot(*(cps[t0:, i, None, :] - fires[None]).transpose(2, 0, 1))
        inside = np.argwhere(d <= radius[None])
        if len(inside):
            first.append(int(inside[0, 1]))
            when.append(int(inside[0, 0]) + t0)
        else:
            first.append(-1)
            when.append(-1)
    return [int(k) for k in nearest], first, when


def _recheck_nearest(w: Witness) -> RecheckResult:
    s = loads_scenario(w.data["scenario_toml"])
    reading = w.data.get("allocation_reading", s.sim.allocation)
    tr = _trace(s, allocation=reading, steps=w.data.get("replay_steps"))
    nearest, first, when = _first_reached(tr, s, s.sim.startup_steps)
    wrong = [i for i in range(len(first)) if first[i] != nearest[i]]
    # The message quotes which fires the robots reach first: the replay must agree on those too.
    same_fires = [first[i] for i in wrong] == list(w.data.get("fires", [first[i] for i in wrong]))
    return RecheckResult(wrong == list(w.data["robots"]) and same_fires,
                         f"{_REFERENCE}, numpy distances to fire centres",
                         f"allocation {reading}: robots {[i + 1 for i in wrong]} first reach "
                         f"fires {[first[i] + 1 if first[i] >= 0 else 'none' for i in wrong]} "
                         f"(steps "
                         f"{[when[i] for i in wrong]}), nearest are "
                         f"{[nearest[i] + 1 for i in wrong]}",
                         shares_code_with_finder=not w.data.get("finder_is_kernel", True))


def _allocation_run(s, reading: str):
    """A recorded run under allocation ``reading``: the simulator when it accepts the reading,
    else the reference stepper (then the re-check shares code with the finder, and says so)."""
    if reading == s.sim.allocation:
        return simulate(s, record=True), True
    try:
        alt = dataclasses.replace(s, sim=dataclasses.replace(s.sim, allocation=reading))
        return simulate(loads_scenario(dumps_scenario(alt)), record=True), True
    except ApfcheckError:  # a simulator (or scenario schema) without this reading
        return reference_run(s, allocation=reading), False


@claim(
    id="sim.nearest-fire",
    source="§3 Simulation Outputs",
    statement="The robots, starting from random positions, reached the nearest fires.",
    needs=("fires",),
)
def check_nearest_fire(ctx):
    s = ctx.scenario
    toml = _fixed_toml(dumps_scenario(s))
    fixed = loads_scenario(toml)
    t0 = s.sim.startup_steps
    # The headline runs the scenario's own allocation rule: the claim is about what the
    # robots of this scenario do.  Where that rule is one reading of an open choice (paper:
    # apfcheck's capped nearest-energy reading of "distance and energy"), the other readings
    # are the assumption's, and the sensitivity pass re-runs the check under each of them.
    reading = s.sim.allocation
    run, by_kernel = _allocation_run(fixed, reading)
    nearest, first, when = _first_reached(run, fixed, t0)
    wrong = [i for i in range(len(first)) if first[i] != nearest[i]]
    assumption = _allocation_assumption(s)
    others = [] if assumption is None else [
        r.name for r in assumption.readings if r.as_dict().get("sim.allocation") != reading]
    evidence = {"allocation_reading": reading, "preset_allocation": s.sim.allocation,
                "allocation_assumption": None if assumption is None else assumption.id,
                "other_allocation_readings": others,
                "nearest_fire": [k + 1 for k in nearest],
                "first_fire_reached": [k + 1 for k in first], "first_reached_step": when,
                "finder": "apfcheck.sim" if by_kernel else "reference stepper"}
    said = (f"allocation {reading}" + (
        f" (the scenario's reading of an open choice, assumption {assumption.id!r}; other "
        f"readings: {', '.join(others)})" if assumption is not None and others else
        " (the scenario's own rule)"))
    corrected = _allocation_sub_result(s, toml)
    kwargs = {"evidence": evidence, "corrected": corrected}
    budget = {"episodes": 1, "seed": s.sim.seed, "steps": int(run.positions.shape[0] - 1)}
    if wrong:
        # A robot that reaches no fire is a witness at the run's last step.
        last = int(run.positions.shape[0] - 1)
        return Verdict.refuted(
            f"{said}: {_wrong_fires(wrong, first, nearest, last)} "
            f"at the main-loop start (step {t0})",
            _witness(toml, max(when[i] if when[i] >= 0 else last for i in wrong), wrong,
                     _recheck_nearest,
                     fires=[first[i] for i in wrong],
                     allocation_reading=reading, finder_is_kernel=by_kernel,
                     replay_steps=(max(when) + 1) if min(when) >= 0 else None), **kwargs)
    return Verdict.not_refuted(
        f"{said}: every robot first reached its nearest fire ({[k + 1 for k in first]})",
        budget=budget, **kwargs)


def _wrong_fires(wrong: list[int], first: list[int], nearest: list[int], steps: int) -> str:
    """The robots that first reach another fire than the nearest, and those that reach none."""
    reached = [i for i in wrong if first[i] >= 0]
    missed = [i for i in wrong if first[i] < 0]
    parts = []
    if reached:
        parts.append(f"robots {[i + 1 for i in reached]} first reach fires "
                     f"{[first[i] + 1 for i in reached]} although fires "
                     f"{[nearest[i] + 1 for i in reached]} are nearest")
    if missed:
        parts.append(f"robots {[i + 1 for i in missed]} reach no fire in {steps} steps "
                     f"although fires {[nearest[i] + 1 for i in missed]} are nearest")
    return "; ".join(parts)


def _allocation_assumption(s):
    """The scenario's assumption whose readings set ``sim.allocation``, or None."""
    return next((a for a in s.assumptions
                 if any("sim.allocation" in r.as_dict() for r in a.readings)), None)


def _allocation_sub_result(s, toml: str) -> Corrected:
    """apfcheck's capped nearest-energy reading: robots head for the fire the rule assigns
    (brute force over balanced assignments, recomputed independently of the simulator)."""
    t0 = s.sim.startup_steps
    r = simulate(loads_scenario(toml), steps=2, record=True)
    fires = np.array([f.center for f in s.fires])
    nearest = np.linalg.norm(r.control_points[t0][:, None, :] - fires[None], axis=-1).argmin(1)
    pursued = np.linalg.norm(r.targets[t0 + 1][:, None, :] - fires[None], axis=-1).argmin(1)
    rule = _rule_targets(s, r.control_points[t0], r.battery[t0])
    agree = all(rule[i] == int(pursued[i]) for i in range(len(rule)) if rule[i] >= 0)
    if s.sim.allocation == "nearest-energy":
        statement = ("Robots head for the fire their allocation rule assigns (nearest-energy: "
                     "minimum total distance x recharge_to / battery over balanced "
                     "assignments, at most ceil(n/F) robots per fire; the cap is apfcheck's, "
                     "not the text's), which need not be the nearest.")
    else:
        statement = (f"Robots head for the fire their allocation rule assigns "
                     f"({s.sim.allocation}"
                     + (": the first fire still burning" if s.sim.allocation == "fixed-order"
                        else "") + "), which need not be the nearest.")
    budget = {"steps_checked": 1, "step": t0,
              "method": "independent recomputation of the rule (brute force)",
              "robots_not_sent_to_nearest": [int(i) + 1 for i in np.flatnonzero(
                  pursued != nearest)]}
    if agree:
        return Corrected(statement, Verdict.not_refuted(
            f"the pursued fires {(pursued + 1).tolist()} equal the rule's "
            f"{[f + 1 for f in rule]}", budget=budget))
    return Corrected(statement, Verdict.inconclusive(
        "the simulator's assignment differs from the brute-force rule",
        reason=f"pursued {(pursued + 1).tolist()} vs rule {[f + 1 for f in rule]}"))
