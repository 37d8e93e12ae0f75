"""The simulation loop: allocate the batch arrays, drive the kernels, freeze the results.

:func:`simulate` runs one scenario; :func:`simulate_batch` runs many structurally equal
scenarios at once (state arrays of shape (B, N, ...)).  Without a safety filter the compiled
kernel runs whole episodes, ``nearest-energy`` re-assignments included (Python and scipy only
for unicycles and very large teams, see :func:`_kernel_assignment`); with a filter, Python
solves one QP per scenario and step between the kernel's two phases.  This module must not
restate the step (see :mod:`apfcheck.sim.kernels`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from apfcheck.errors import InvalidArgument
from apfcheck.numerics import row_norms
from apfcheck.scenario import Scenario, limits
from apfcheck.scenario.model import ENGINES, FILTERS
from apfcheck.sim.allocation import assign_rows
from apfcheck.sim.controller import apply_filter
from apfcheck.sim.result import Event, Extremum, SimResult
from apfcheck.sim.state import MAX_EVENTS, EventKind, P, build_batch

__all__ = ["score_poses", "simulate", "simulate_batch", "with_overrides"]

_RPS_KINDS = (int(EventKind.COLLISION), int(EventKind.BOUNDARY), int(EventKind.WHEEL))


def with_overrides(scenario: Scenario, *, steps: int | None = None, seed: int | None = None,
                   filter: str | None = None, engine: str | None = None) -> Scenario:
    """The scenario with ``sim.steps``, ``sim.seed``, ``sim.filter`` or ``sim.engine``
    replaced (validated).

    A new ``seed`` re-draws sampled starts, headings and start-up targets.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> with_overrides(load_scenario("paper"), steps=10).sim.steps
    10
    """
    if not isinstance(scenario, Scenario):
        raise InvalidArgument(f"scenario must be a Scenario, got {type(scenario).__name__}")
    changes = {}
    if steps is not None:
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise InvalidArgument(f"steps must be a positive int, got steps={steps!r}")
        changes["steps"] = steps
    if seed is not None:
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32:
            raise InvalidArgument(f"seed must be an int in [0, 2**32), got seed={seed!r}")
        changes["seed"] = seed
    if filter is not None:
        if filter not in FILTERS:
            raise InvalidArgument(f"filter must be one of {', '.join(FILTERS)}, "
                                  f"got filter={filter!r}")
        changes["filter"] = filter
    if engine is not None:
        if engine not in ENGINES:
            raise InvalidArgument(f"engine must be one of {', '.join(ENGINES)}, "
                                  f"got engine={engine!r}")
        changes["engine"] = engine
    if not changes:
        return scenario
    from apfcheck.scenario.io import derive

    # Every key is checked as a file's would be; the cross-field checks are not re-run, since
    # these four keys take part in none of them: re-running them would only judge the base
    # again, which simulate takes as given (kernel probes put bodies in contact on purpose).
    return derive(scenario, {f"sim.{k}": v for k, v in changes.items()}, geometry=False)


def simulate(scenario: Scenario, *, steps: int | None = None, seed: int | None = None,
             filter: str | None = None, record: bool = True,
             engine: str | None = None, force: bool = False,
             progress: Callable[[int, int], None] | None = None) -> SimResult:
    """Simulate one episode of ``scenario``.

    Parameters
    ----------
    scenario
        A validated scenario.
    steps, seed, filter, engine
        Override ``sim.steps`` (main-loop steps), ``sim.seed``, ``sim.filter`` and
        ``sim.engine`` (``"robotarium"`` needs the optional ``[robotarium]`` extra).
    record
        Keep full traces (positions, battery, ...).  Monitors and the summary never need them.
    force
        Run even when the estimated memory or work is over the budgets of
        :mod:`apfcheck.scenario.limits` (also lifted inside ``limits.forced()``).
    progress
        ``progress(steps_done, steps_total)``, see :func:`simulate_batch`.

    Returns
    -------
    SimResult

    Raises
    ------
    InvalidArgument
        On a bad argument.
    InvalidScenario
        If the run is over a budget and not forced (before anything is allocated).
    SolverFailure
        If a filter is asked for and :mod:`apfcheck.cbf` is missing.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> r = simulate(load_scenario("paper"), steps=5, record=False)
    >>> r.steps_run, r.recorded
    (5, False)
    """
    return simulate_batch([scenario], steps=steps, seed=seed, filter=filter, record=record,
                          engine=engine, force=force, progress=progress)[0]


def simulate_batch(scenarios: Sequence[Scenario], *, steps: int | None = None,
                   seed: int | None = None, filter: str | None = None,
                   record: bool = False, engine: str | None = None,
                   force: bool = False,
                   progress: Callable[[int, int], None] | None = None
                   ) -> tuple[SimResult, ...]:
    """Simulate structurally equal scenarios together, one result per scenario.

    All scenarios must share robot, fire, tree and repeller counts, allocation, filter and
    step budget; their numbers (starts, batteries, gains, dt, geometry) may all differ.  With
    ``record=False`` only monitors and summaries are kept: a batch of 1000 x 5 robots over 3000
    steps needs a few MB.

    ``progress(steps_done, steps_total)``, summed over the batch, is called whenever control
    returns to Python: after every step with ``filter="cbf"``, and where the compiled
    kernels pause (a re-assignment, a fallback solve) otherwise, since those run whole
    episodes in one call; the last call has ``steps_done == steps_total`` (the steps actually
    run).  Asking for progress never changes the results.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> s = load_scenario("paper")
    >>> rs = simulate_batch([s, with_overrides(s, seed=7)], steps=50)
    >>> len(rs), rs[0].steps_run
    (2, 50)
    """
    if not isinstance(record, bool):
        raise InvalidArgument(f"record must be a bool, got record={record!r}")
    if progress is not None and not callable(progress):
        raise InvalidArgument(f"progress must be callable or None, got progress={progress!r}")
    if isinstance(scenarios, Scenario):
        scenarios = [scenarios]
    if not isinstance(scenarios, Sequence) or isinstance(scenarios, str):
        raise InvalidArgument(f"scenarios must be a sequence of Scenario, got "
                              f"{type(scenarios).__name__}")
    scenarios = [with_overrides(s, steps=steps, seed=seed, filter=filter, engine=engine)
                 for s in scenarios]
    if scenarios and not force:
        # Refuse before allocating: a run over budget would die of MemoryError or run for hours.
        first = scenarios[0]
        p = first.potential
        reps = len(first.trees) + (len(first.fires) * len(p.fire_rho0) if p.fires_repel else 0)
        limits.check_sim_budget(robots=first.robots.count,
                                steps=first.sim.steps + first.sim.startup_steps,
                                repellers=reps, fires=len(first.fires), batch=len(scenarios),
                                record=record, allocation=first.sim.allocation,
                                filter=first.sim.filter)
    if scenarios and scenarios[0].sim.engine == "robotarium":
        # One Robotarium instance per episode: the scenarios run one after the other.
        from apfcheck.sim.robotarium_engine import check_supported, import_rps

        import_rps()
        for s in scenarios:
            check_supported(s)
        return tuple(r for s in scenarios for r in _run([s], build_batch([s]), record))
    st = build_batch(scenarios)
    return _run(scenarios, st, record, progress)


def score_poses(scenario: Scenario, poses: np.ndarray, *, record: bool = False) -> SimResult:
    """The kernels' bookkeeping on given poses: ``poses`` (S, N, 3) rows ``[x, y, theta]``
    replace the motion, ``S - 1 = startup_steps + steps`` of ``scenario`` (see
    :func:`apfcheck.sim.recorded.score_trajectory`, which validates and documents this).

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> s = with_overrides(load_scenario("paper"), steps=2)
    >>> score_poses(s, np.zeros((3, 5, 3)) + [[[0.1 * i, 0.0, 0.0] for i in range(5)]]
    ...             ).steps_run
    2
    """
    poses = np.asarray(poses, dtype=float)
    total = scenario.sim.startup_steps + scenario.sim.steps
    n = scenario.robots.count
    if poses.shape != (total + 1, n, 3):
        raise InvalidArgument(f"poses must have shape {(total + 1, n, 3)} (startup_steps + "
                              f"steps + 1, robots.count, 3), got {poses.shape}")
    p = scenario.potential
    reps = len(scenario.trees) + (len(scenario.fires) * len(p.fire_rho0) if p.fires_repel
                                  else 0)
    limits.check_sim_budget(robots=n, steps=total, repellers=reps, fires=len(scenario.fires),
                            record=record)
    st = build_batch([scenario])
    st.positions[0] = poses[0, :, :2]
    st.headings[0] = poses[0, :, 2]
    (result,) = _run([scenario], st, record, trace=poses)
    return result


def _run(scenarios: list[Scenario], st, record: bool,
         progress: Callable[[int, int], None] | None = None, *,
         trace: np.ndarray | None = None) -> tuple[SimResult, ...]:
    # The kernels compiled with this batch's own potential (the paper's: the module itself).
    from apfcheck.sim.codegen import kernels_for

    K = kernels_for(scenarios)
    b, n = st.battery.shape
    nf, nm = st.intensity.shape[1], st.trees.shape[1]
    total = int(st.params[0, P.STARTUP_STEPS] + st.params[0, P.STEPS])
    filt = scenarios[0].sim.filter
    tlen = total + 1 if record else 1
    step = np.zeros(b, dtype=np.int64)
    done = np.zeros(b, dtype=np.bool_)
    prev_avail = np.full((b, n), -1, dtype=np.int8)
    prev_burn = np.full((b, nf), -1, dtype=np.int8)
    mode_now = np.zeros((b, n), dtype=np.int64)
    cp_work = np.zeros((b, n, 2))
    target_now = np.zeros((b, n, 2))
    u = np.zeros((b, n, 2))
    need = np.zeros(b, dtype=np.bool_)
    flags_pair = np.zeros((b, n, n, 2), dtype=np.uint8)
    flags_tree = np.zeros((b, n, max(nm, 1)), dtype=np.uint8)
    # Per robot: outside the bounds, over the wheel cap, non-finite force already logged.
    flags_robot = np.zeros((b, n, 3), dtype=np.uint8)
    stuck_i = np.full((b, n), -1, dtype=np.int64)
    stuck_f = np.zeros((b, n, 3))
    acc = np.zeros((b, K.N_ACC))
    for col in (K.A_PAIR, K.A_TREE, K.A_GAP, K.A_ARENA, K.A_COLL):
        acc[:, col] = np.inf
        acc[:, col + 1] = -1
    minbatt = np.zeros((b, n, 2))
    minbatt[:, :, 0] = st.battery
    fire_out = np.full((b, nf), -1, dtype=np.int64)
    # Events one step can log at most (pairs, trees, per-robot kinds, fires): the kernels
    # stop before a step that might not fit, and the buffer grows (to MAX_EVENTS at most).
    room = n * (n - 1) + n * nm + 7 * n + nf + 1
    grows = (trace is None and scenarios[0].sim.engine != "robotarium"
             and filt in ("none", "robotarium"))
    cap = min(MAX_EVENTS, max(EVENT_BUFFER_START, room)) if grows else MAX_EVENTS
    events = np.zeros((b, cap, 4), dtype=np.int32)
    ev_val = np.zeros((b, cap))
    ev_count = np.zeros(b, dtype=np.int64)
    min_barrier = np.full((b, total + 1), np.nan)
    tr = (np.zeros((b, tlen, n, 2)), np.zeros((b, tlen, n)), np.zeros((b, tlen, n, 2)),
          np.zeros((b, tlen, n)), np.zeros((b, tlen, nf)), np.zeros((b, tlen, n), dtype=np.int64),
          np.zeros((b, tlen, n, 2)))
    pos, head, batt, inten = st.positions, st.headings, st.battery, st.intensity
    poses0 = np.concatenate([pos, head[:, :, None]], axis=2)
    K.check_state(st.params, st.trees, pos, head, step, flags_pair, flags_tree, flags_robot, acc,
                  events, ev_val, ev_count, min_barrier)
    if record:
        for k in range(b):
            K._record_one(k, 0, st.params, pos, head, batt, inten, mode_now, target_now, *tr)
    filter_events: list[list[Event]] = [[] for _ in range(b)]
    kassign, fw, iw = _kernel_assignment(scenarios, n, nf)

    def grow() -> None:
        nonlocal events, ev_val
        cap = events.shape[1]
        need_cap = int(ev_count.max()) + room
        if cap >= MAX_EVENTS or need_cap <= cap:
            return
        new = min(MAX_EVENTS, max(4 * cap, need_cap))
        # Fresh zeroed buffers are mapped lazily; only the logged rows are copied.
        grown = np.zeros((b, new, 4), dtype=np.int32), np.zeros((b, new))
        K.copy_events(events, ev_val, *grown, ev_count)
        events, ev_val = grown

    def reassign(which: np.ndarray) -> None:
        ks = np.flatnonzero(which)
        par = st.params[ks]
        low, rech = par[:, P.LOW], par[:, P.RECHARGE_TO]
        burning = inten[ks] > par[:, P.FIRE_THRESHOLD, None]
        bat = batt[ks]
        # One conversion to plain lists for the whole set: per scenario, the assignment is a
        # few scalar operations and one small linear_sum_assignment.
        rows = zip(_control_points(pos[ks], head[ks], par).tolist(), bat.tolist(),
                   st.fires[ks, :, :2].tolist(), burning.tolist(), low.tolist(), rech.tolist(),
                   (par[:, P.NEAREST] > 0.5).tolist(), strict=True)
        st.assign[ks] = [assign_rows(*row) for row in rows]
        prev_avail[ks] = ((bat >= low[:, None]) & (bat > 0)).astype(np.int8)
        prev_burn[ks] = burning.astype(np.int8)

    if trace is not None:
        _drive_trace(trace, st, locals())
    elif scenarios[0].sim.engine == "robotarium":
        _drive_robotarium(scenarios[0], st, record, filter_events[0], locals())
    elif filt == "robotarium":
        # The certificate's QP solved exactly inside the kernel; Clarabel only where the
        # compiled solve gives no verified answer (e.g. a state with some h < 0).
        from apfcheck.cbf.compiled import qp_work

        qw = (*(np.stack([a] * b) for a in qp_work(n)), np.zeros((b, n, 2)))
        fallback = np.zeros(b, dtype=np.bool_)
        while not done.all():
            grow()
            K.advance_robotarium(st.params, st.rep, st.fires, st.trees, st.startup_targets,
                                 pos, head, batt, inten, st.assign, step, done, prev_avail,
                                 prev_burn, mode_now, target_now, u, need, fallback,
                                 flags_pair, flags_tree, flags_robot, stuck_i, stuck_f, acc,
                                 minbatt, fire_out, events, ev_val, ev_count, min_barrier,
                                 cp_work, kassign, fw, iw, room, qw, record, *tr)
            if need.any():
                reassign(need)
            if progress is not None:
                progress(int(step.sum()), b * total)
            if not fallback.any():
                continue
            ks = np.flatnonzero(fallback)
            for k in ks:
                pts = _control_points(pos[k], head[k], st.params[k])
                u[k], bad = filtered_input(filt, pts, u[k], scenarios[k],
                                           startup=step[k] < st.params[k, P.STARTUP_STEPS])
                if bad is not None:
                    filter_events[k].append(Event(int(step[k]) + 1, "filter", tuple(range(n)),
                                                  {"status": bad}))
            # One step for the fallback scenarios only: the others are held as done.
            held = ~fallback & ~done
            done[held] = True
            K.apply_all(u, st.params, st.fires, st.trees, pos, head, batt, inten, step, done,
                        mode_now, target_now, flags_pair, flags_tree, flags_robot, stuck_i,
                        stuck_f, acc, minbatt, fire_out, events, ev_val, ev_count, min_barrier,
                        cp_work, record, *tr)
            done[held] = False
            if progress is not None:
                progress(int(step.sum()), b * total)
    elif filt == "none":
        while not done.all():
            grow()
            K.advance(st.params, st.rep, st.fires, st.trees, st.startup_targets, pos, head, batt,
                      inten, st.assign, step, done, prev_avail, prev_burn, mode_now, target_now,
                      u, need, flags_pair, flags_tree, flags_robot, stuck_i, stuck_f, acc,
                      minbatt, fire_out, events, ev_val, ev_count, min_barrier, cp_work, kassign,
                      fw, iw, room, record, *tr)
            if need.any():
                reassign(need)
            if progress is not None:
                progress(int(step.sum()), b * total)
    else:
        while not done.all():
            K.nominal_all(st.params, st.rep, st.fires, st.startup_targets, pos, head, batt,
                          inten, st.assign, step, done, prev_avail, prev_burn, mode_now,
                          target_now, u, need, cp_work, flags_robot, events, ev_val,
                          ev_count, kassign, fw, iw)
            if need.any():
                reassign(need)
                continue
            for k in np.flatnonzero(~done):
                pts = _control_points(pos[k], head[k], st.params[k])
                u[k], bad = filtered_input(filt, pts, u[k], scenarios[k],
                                           startup=step[k] < st.params[k, P.STARTUP_STEPS])
                if bad is not None:
                    filter_events[k].append(Event(int(step[k]) + 1, "filter", tuple(range(n)),
                                                  {"status": bad}))
            K.apply_all(u, st.params, st.fires, st.trees, pos, head, batt, inten, step, done,
                        mode_now, target_now, flags_pair, flags_tree, flags_robot, stuck_i,
                        stuck_f, acc, minbatt, fire_out, events, ev_val, ev_count, min_barrier,
                        cp_work, record, *tr)
            if progress is not None:
                progress(int(step.sum()), b * total)
    if progress is not None:
        progress(int(step.sum()), int(step.sum()))
    # One conversion of the small per-scenario tables to Python numbers for the whole batch.
    steps_l, count_l, acc_l = step.tolist(), ev_count.tolist(), acc.tolist()
    minbatt_l, out_l = minbatt.tolist(), fire_out.tolist()
    results = []
    for k, s in enumerate(scenarios):
        t_end = steps_l[k]
        kept = min(count_l[k], events.shape[1])
        rows, vals = events[k, :kept, :4].copy(), ev_val[k, :kept].copy()
        if trace is not None:
            # Given poses: the scenario's controller never drove them.
            keep = rows[:, 1] != int(EventKind.NON_FINITE_FORCE)
            rows, vals = rows[keep], vals[keep]
        elif s.sim.engine == "robotarium":
            # rps's own checks decide these kinds there (see robotarium_engine).
            keep = ~np.isin(rows[:, 1], _RPS_KINDS)
            rows, vals = rows[keep], vals[keep]
        table = (rows, vals, tuple(filter_events[k]))
        traces = {}
        if record:
            names = ("positions", "headings", "control_points", "battery", "fire_intensity",
                     "mode", "targets")
            for name, arr in zip(names, tr, strict=True):
                traces[name] = arr[k, : t_end + 1].copy()
            if t_end >= 1:
                traces["mode"][0] = traces["mode"][1]
                traces["targets"][0] = traces["targets"][1]
        a = acc_l[k]
        results.append(SimResult(
            scenario=s, steps_run=t_end, dt=s.sim.dt, startup_steps=s.sim.startup_steps,
            filter=s.sim.filter, event_table=table,
            min_barrier=min_barrier[k, : t_end + 1].copy(),
            min_robot_distance=Extremum(a[K.A_PAIR], int(a[K.A_PAIR_T]), _pair(a, K.A_PAIR_I)),
            min_tree_distance=Extremum(a[K.A_TREE], int(a[K.A_TREE_T]), _one(a, K.A_TREE_I),
                                       int(a[K.A_TREE_M]) if a[K.A_TREE_T] >= 0 else -1),
            min_tree_gap=Extremum(a[K.A_GAP], int(a[K.A_GAP_T]), _one(a, K.A_GAP_I),
                                  int(a[K.A_GAP_M]) if a[K.A_GAP_T] >= 0 else -1),
            min_arena_margin=Extremum(a[K.A_ARENA], int(a[K.A_ARENA_T]), _one(a, K.A_ARENA_I)),
            min_collision_gap=Extremum(a[K.A_COLL], int(a[K.A_COLL_T]), _pair(a, K.A_COLL_I)),
            min_battery=tuple(Extremum(v, int(t), (i,)) for i, (v, t) in enumerate(minbatt_l[k])),
            fires_out_step=tuple(x if x >= 0 else None for x in out_l[k]),
            final_battery=batt[k].copy(), final_intensity=inten[k].copy(),
            events_dropped=max(count_l[k] - events.shape[1], 0),
            initial_poses=poses0[k].copy(), startup_targets=st.startup_targets[k].copy(),
            engine="trace" if trace is not None else s.sim.engine,
            **traces))
    return tuple(results)


#: Initial per-scenario capacity of the event buffer (grown on demand up to MAX_EVENTS).
EVENT_BUFFER_START = 1024


#: Largest robots x (robots + fires) whose ``nearest-energy`` assignment the kernel solves
#: itself (one scratch cost matrix of that many doubles, 8 MiB); larger teams use scipy.
#: Both run the same algorithm, so the answer does not depend on the route.
KERNEL_ASSIGNMENT_MAX_CELLS = 1 << 20


def _kernel_assignment(scenarios: list[Scenario], n: int, nf: int) -> tuple:
    """Which scenarios the kernel re-assigns itself, and its scratch arrays.

    Only ``nearest-energy`` with single-integrator robots: there the control points are the
    centres, so the kernel's costs are the Python path's to the bit (a unicycle's point ahead
    would take numpy's cos/sin on one side and libm's on the other)."""
    cells = n * (n + nf)
    ok = [s.sim.allocation == "nearest-energy" and s.robots.dynamics == "single_integrator"
          and cells <= KERNEL_ASSIGNMENT_MAX_CELLS for s in scenarios]
    kassign = np.array(ok, dtype=np.uint8)
    m = n + nf
    size = cells if kassign.any() else 1
    fw = (np.zeros(size), np.zeros(m), np.zeros(m), np.zeros(m))
    iw = tuple(np.zeros(m, dtype=np.int64) for _ in range(8))
    return kassign, fw, iw


def _drive_robotarium(s: Scenario, st, record: bool, extra: list[Event], w: dict) -> None:
    """Run the single scenario of ``st`` with rps moving the robots (see
    :mod:`apfcheck.sim.robotarium_engine`); the kernels keep the books."""
    from apfcheck.sim.robotarium_engine import RobotariumStepper

    K = w["K"]  # the kernels compiled with this scenario's own potential (see _run)
    pos, head = st.positions, st.headings
    stepper = RobotariumStepper(s, w["poses0"][0], st.startup_targets[0])
    st.params[0, P.EXTERNAL_MOTION] = 1.0
    step, done, need, u, cp_work = w["step"], w["done"], w["need"], w["u"], w["cp_work"]
    n = pos.shape[1]
    while not done[0]:
        K.nominal_all(st.params, st.rep, st.fires, st.startup_targets, pos, head, st.battery,
                      st.intensity, st.assign, step, done, w["prev_avail"], w["prev_burn"],
                      w["mode_now"], w["target_now"], u, need, cp_work, w["flags_robot"],
                      w["events"], w["ev_val"], w["ev_count"], w["kassign"], w["fw"], w["iw"])
        if need[0]:
            w["reassign"](need)
            continue
        t = int(step[0])
        dxi, bad = stepper.command(u[0], startup=t < st.params[0, P.STARTUP_STEPS])
        if bad is not None:
            extra.append(Event(t + 1, "filter", tuple(range(n)), {"status": bad}))
        errors = stepper.step(dxi)
        extra.extend(stepper.events(errors, t, t + 1))
        # External motion: u carries the previous centres (the distance cost) and cp_work
        # keeps the control points the step started from (pre-step zone tests).
        u[0] = pos[0]
        poses = stepper.poses
        pos[0] = poses[:, :2]
        head[0] = poses[:, 2]
        K.apply_all(u, st.params, st.fires, st.trees, pos, head, st.battery, st.intensity,
                    step, done, w["mode_now"], w["target_now"], w["flags_pair"],
                    w["flags_tree"], w["flags_robot"], w["stuck_i"], w["stuck_f"], w["acc"],
                    w["minbatt"], w["fire_out"], w["events"], w["ev_val"], w["ev_count"],
                    w["min_barrier"], cp_work, record, *w["tr"])
    # rps checks the state it steps from; the final state gets the same check.
    extra.extend(stepper.events(stepper.check(), int(step[0]), int(step[0])))


def _drive_trace(poses: np.ndarray, st, w: dict) -> None:
    """Run the single scenario of ``st`` on recorded ``poses`` (S, N, 3): the kernels keep the
    books (targets, battery, dock, fires, checks) while the motion is read, not integrated."""
    K = w["K"]
    pos, head = st.positions, st.headings
    st.params[0, P.EXTERNAL_MOTION] = 1.0
    step, done, need, u, cp_work = w["step"], w["done"], w["need"], w["u"], w["cp_work"]
    while not done[0]:
        # The nominal phase sets targets and modes and leaves the step's starting control
        # points in cp_work; its velocities are not used.
        K.nominal_all(st.params, st.rep, st.fires, st.startup_targets, pos, head, st.battery,
                      st.intensity, st.assign, step, done, w["prev_avail"], w["prev_burn"],
                      w["mode_now"], w["target_now"], u, need, cp_work, w["flags_robot"],
                      w["events"], w["ev_val"], w["ev_count"], w["kassign"], w["fw"], w["iw"])
        if need[0]:
            w["reassign"](need)
            continue
        t = int(step[0])
        u[0] = pos[0]  # external motion: the previous centres (the distance cost)
        pos[0] = poses[t + 1, :, :2]
        head[0] = poses[t + 1, :, 2]
        K.apply_all(u, st.params, st.fires, st.trees, pos, head, st.battery, st.intensity,
                    step, done, w["mode_now"], w["target_now"], w["flags_pair"],
                    w["flags_tree"], w["flags_robot"], w["stuck_i"], w["stuck_f"], w["acc"],
                    w["minbatt"], w["fire_out"], w["events"], w["ev_val"], w["ev_count"],
                    w["min_barrier"], cp_work, w["record"], *w["tr"])


def filtered_input(filt: str, points: np.ndarray, u_nominal: np.ndarray, scenario: Scenario,
                   *, startup: bool) -> tuple[np.ndarray, str | None]:
    """One step's filtered input (N, 2), and the first status other than optimal (or None).

    In the start-up phase the published script filters twice: barrier, every velocity above
    ``robots.max_speed`` scaled to it, barrier again.  The main loop filters once.
    """
    out = apply_filter(filt, points, u_nominal.copy(), scenario)
    bad = out.status if out.status != "optimal" else None
    if not startup:
        return out.u, bad
    u = clip_columns(out.u, scenario.robots.max_speed)
    again = apply_filter(filt, points, u, scenario)
    if bad is None and again.status != "optimal":
        bad = again.status
    return again.u, bad


def clip_columns(u: np.ndarray, limit: float) -> np.ndarray:
    """Each row of ``u`` (N, 2) with norm above ``limit`` scaled to ``limit`` (the kernels'
    arithmetic: ``u *= limit / norm``).

    Examples
    --------
    >>> clip_columns(np.array([[0.3, 0.4], [0.01, 0.0]]), 0.1).round(12).tolist()
    [[0.06, 0.08], [0.01, 0.0]]
    """
    u = np.array(u, dtype=float)
    norms = row_norms(u)  # sqrt(x*x + y*y), hypot only where the squares overflow
    for i in np.flatnonzero(norms > limit):
        u[i, 0] *= limit / norms[i]
        u[i, 1] *= limit / norms[i]
    return u


def _pair(a: list[float], col: int) -> tuple[int, ...]:
    return (int(a[col]), int(a[col + 1])) if a[col - 1] >= 0 else ()


def _one(a: list[float], col: int) -> tuple[int, ...]:
    return (int(a[col]),) if a[col - 1] >= 0 else ()


def _control_points(pos: np.ndarray, head: np.ndarray, par: np.ndarray) -> np.ndarray:
    """Control points of (..., N, 2) positions under (..., len(P)) parameters."""
    uni = (par[..., P.UNICYCLE] > 0.5)[..., None, None]
    if not uni.any():
        return pos.copy()
    lp = par[..., P.PROJECTION, None, None]
    ahead = pos + lp * np.stack([np.cos(head), np.sin(head)], axis=-1)
    return np.where(uni, ahead, pos)
