"""The simulation loop: allocate the batch records, drive the kernels, freeze the results.

:func:`simulate` runs one scenario; :func:`simulate_batch` runs many structurally equal
scenarios at once (state arrays of shape (B, N, ...)).  Without a safety filter the compiled
kernel runs whole episodes, ``nearest-energy`` re-assignments included (Python and scipy only
for unicycles and very large teams, see :func:`_kernel_assignment`); with a filter, Python
solves one QP per scenario and step between the kernel's two phases.  This module must not
restate the step (see :mod:`apfcheck.sim.kernels`).

The kernels work on the named records of :mod:`apfcheck.sim.state` (:func:`new_records`
allocates them); :class:`_Run` holds one batch in flight, and one driver per route
(compiled episodes, a filter in Python, motion from outside) calls the kernels.
"""

from __future__ import annotations

import dataclasses
import types
from collections.abc import Callable, Sequence

import numpy as np

from apfcheck.errors import InvalidArgument
from apfcheck.numerics import row_norms
from apfcheck.scenario import Scenario, limits
from apfcheck.scenario.model import ENGINES, FILTERS
from apfcheck.sim import state as cols
from apfcheck.sim.allocation import assign_rows
from apfcheck.sim.controller import apply_filter
from apfcheck.sim.result import Event, Extremum, SimResult
from apfcheck.sim.state import (
    MAX_EVENTS,
    BatchState,
    Checks,
    EventKind,
    Log,
    P,
    State,
    Tables,
    Trace,
    Work,
    build_batch,
)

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
    run = _Run.start(scenarios, st, record, trace)
    filt = scenarios[0].sim.filter
    if trace is not None:
        _drive_external(run, _TraceMotion(trace))
    elif scenarios[0].sim.engine == "robotarium":
        _drive_external(run, _RpsMotion(run))
    elif filt in ("none", "robotarium"):
        _drive_compiled(run, progress, certified=filt == "robotarium")
    else:
        _drive_filtered(run, progress)
    if progress is not None:
        done = int(run.s.step.sum())
        progress(done, done)
    return run.freeze()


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


def new_records(st: BatchState, *, record: bool = False, steps: int | None = None,
                events: int = MAX_EVENTS, scenarios: list[Scenario] | None = None
                ) -> tuple[Tables, State, Checks, Log, Work, Trace]:
    """Fresh kernel records for the batch ``st`` at step 0 (nothing checked or logged yet).

    ``steps`` (default: the batch's start-up plus main-loop steps) sizes the barrier and trace
    rows, ``events`` the event buffer; ``scenarios`` decide the compiled assignment (none
    without them).

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> tb, s, ch, log, wk, tr = new_records(build_batch([load_scenario("paper")]))
    >>> s.u.shape, log.events.shape, tr.pos.shape
    ((1, 5, 2), (1, 4096, 4), (1, 1, 5, 2))
    """
    b, n = st.battery.shape
    nf, nm = st.intensity.shape[1], st.trees.shape[1]
    total = int(st.params[0, P.STARTUP_STEPS] + st.params[0, P.STEPS]) if steps is None \
        else steps
    tlen = total + 1 if record else 1
    tb = Tables(st.params, st.rep, st.fires, st.trees, st.startup_targets)
    minbatt = np.zeros((b, n, 2))
    minbatt[:, :, 0] = st.battery
    s = State(pos=st.positions, head=st.headings, batt=st.battery, inten=st.intensity,
              assign=st.assign, step=np.zeros(b, dtype=np.int64),
              done=np.zeros(b, dtype=np.bool_), need=np.zeros(b, dtype=np.bool_),
              fallback=np.zeros(b, dtype=np.bool_),
              prev_avail=np.full((b, n), -1, dtype=np.int8),
              prev_burn=np.full((b, nf), -1, dtype=np.int8),
              mode=np.zeros((b, n), dtype=np.int64), target=np.zeros((b, n, 2)),
              u=np.zeros((b, n, 2)), cps=np.zeros((b, n, 2)),
              stuck_i=np.full((b, n), -1, dtype=np.int64), stuck_f=np.zeros((b, n, 3)),
              minbatt=minbatt, fire_out=np.full((b, nf), -1, dtype=np.int64))
    acc = np.zeros((b, cols.N_ACC))
    for col in (cols.A_PAIR, cols.A_TREE, cols.A_GAP, cols.A_ARENA, cols.A_COLL):
        acc[:, col] = np.inf
        acc[:, col + 1] = -1
    ch = Checks(np.zeros((b, n, n, 2), dtype=np.uint8),
                np.zeros((b, n, max(nm, 1)), dtype=np.uint8),
                np.zeros((b, n, 3), dtype=np.uint8), acc, np.full((b, total + 1), np.nan))
    log = Log(np.zeros((b, events, 4), dtype=np.int32), np.zeros((b, events)),
              np.zeros(b, dtype=np.int64))
    kassign, fw, iw = _kernel_assignment(scenarios or [], n, nf)
    if scenarios is None:
        kassign = np.zeros(b, dtype=np.uint8)
    # Events one step can log at most (pairs, trees, per-robot kinds, fires): the kernels
    # stop before a step that might not fit, and the buffer grows (to MAX_EVENTS at most).
    room = n * (n - 1) + n * nm + 7 * n + nf + 1
    wk = Work(kassign, fw, iw, room, record)
    tr = Trace(np.zeros((b, tlen, n, 2)), np.zeros((b, tlen, n)), np.zeros((b, tlen, n, 2)),
               np.zeros((b, tlen, n)), np.zeros((b, tlen, nf)),
               np.zeros((b, tlen, n), dtype=np.int64), np.zeros((b, tlen, n, 2)))
    return tb, s, ch, log, wk, tr


@dataclasses.dataclass(eq=False)
class _Run:
    """One batch in flight: its kernels, the records they work on, and the Python side."""

    K: types.ModuleType
    scenarios: list[Scenario]
    tb: Tables
    s: State
    ch: Checks
    log: Log
    wk: Work
    tr: Trace
    poses0: np.ndarray
    total: int
    trace: bool
    filter_events: list[list[Event]]

    @classmethod
    def start(cls, scenarios: list[Scenario], st: BatchState, record: bool,
              trace: np.ndarray | None) -> _Run:
        # The kernels compiled with this batch's own potential (the paper's: the module).
        from apfcheck.sim.codegen import kernels_for

        K = kernels_for(scenarios)
        first = scenarios[0]
        grows = (trace is None and first.sim.engine != "robotarium"
                 and first.sim.filter in ("none", "robotarium"))
        n, nf, nm = st.battery.shape[1], st.intensity.shape[1], st.trees.shape[1]
        room = n * (n - 1) + n * nm + 7 * n + nf + 1
        cap = min(MAX_EVENTS, max(EVENT_BUFFER_START, room)) if grows else MAX_EVENTS
        tb, s, ch, log, wk, tr = new_records(st, record=record, events=cap,
                                             scenarios=scenarios)
        poses0 = np.concatenate([s.pos, s.head[:, :, None]], axis=2)
        K.check_state(tb, s, ch, log)
        if record:
            for k in range(len(scenarios)):
                K._record_one(k, 0, tb, s, tr)
        total = int(st.params[0, P.STARTUP_STEPS] + st.params[0, P.STEPS])
        return cls(K, scenarios, tb, s, ch, log, wk, tr, poses0, total, trace is not None,
                   [[] for _ in scenarios])

    def report(self, progress: Callable[[int, int], None] | None) -> None:
        if progress is not None:
            progress(int(self.s.step.sum()), len(self.scenarios) * self.total)

    def grow(self) -> None:
        """Make room for one more step of every scenario (see :func:`kernels._room`)."""
        log = self.log
        cap = log.events.shape[1]
        need_cap = int(log.ev_count.max()) + self.wk.room
        if cap >= MAX_EVENTS or need_cap <= cap:
            return
        new = min(MAX_EVENTS, max(4 * cap, need_cap))
        # Fresh zeroed buffers are mapped lazily; only the logged rows are copied.
        b = len(self.scenarios)
        grown = Log(np.zeros((b, new, 4), dtype=np.int32), np.zeros((b, new)), log.ev_count)
        self.K.copy_events(log, grown)
        self.log = grown

    def reassign(self, which: np.ndarray) -> None:
        """The ``nearest-energy`` assignment of the scenarios ``which``, in Python."""
        s = self.s
        ks = np.flatnonzero(which)
        par = self.tb.par[ks]
        low, rech = par[:, P.LOW], par[:, P.RECHARGE_TO]
        burning = s.inten[ks] > par[:, P.FIRE_THRESHOLD, None]
        bat = s.batt[ks]
        # One conversion to plain lists for the whole set: per scenario, the assignment is a
        # few scalar operations and one small linear_sum_assignment.
        rows = zip(_control_points(s.pos[ks], s.head[ks], par).tolist(), bat.tolist(),
                   self.tb.fires[ks, :, :2].tolist(), burning.tolist(), low.tolist(),
                   rech.tolist(), (par[:, P.NEAREST] > 0.5).tolist(), strict=True)
        s.assign[ks] = [assign_rows(*row) for row in rows]
        s.prev_avail[ks] = ((bat >= low[:, None]) & (bat > 0)).astype(np.int8)
        s.prev_burn[ks] = burning.astype(np.int8)

    def nominal(self) -> bool:
        """Phase A of every running scenario; False when it had to re-assign first."""
        self.K.nominal_all(self.tb, self.s, self.ch, self.log, self.wk)
        if self.s.need.any():
            self.reassign(self.s.need)
            return False
        return True

    def apply(self) -> None:
        """One step with the velocities in ``s.u`` for every running scenario."""
        self.K.apply_all(self.tb, self.s, self.ch, self.log, self.wk, self.tr)

    def filter_in_python(self, ks) -> None:
        """Replace ``s.u[k]`` by the filtered input of each scenario k of ``ks``."""
        s, n = self.s, self.s.pos.shape[1]
        for k in ks:
            scenario = self.scenarios[k]
            pts = _control_points(s.pos[k], s.head[k], self.tb.par[k])
            s.u[k], bad = filtered_input(scenario.sim.filter, pts, s.u[k], scenario,
                                         startup=s.step[k] < self.tb.par[k, P.STARTUP_STEPS])
            if bad is not None:
                self.filter_events[k].append(Event(int(s.step[k]) + 1, "filter",
                                                   tuple(range(n)), {"status": bad}))

    def freeze(self) -> tuple[SimResult, ...]:
        """The frozen results of the finished batch."""
        s, log = self.s, self.log
        # One conversion of the small per-scenario tables to Python numbers for the batch.
        tables = (s.step.tolist(), log.ev_count.tolist(), self.ch.acc.tolist(),
                  s.minbatt.tolist(), s.fire_out.tolist())
        return tuple(self._result(k, *(t[k] for t in tables))
                     for k in range(len(self.scenarios)))

    def _result(self, k: int, t_end: int, count: int, a: list, minbatt: list,
                out: list) -> SimResult:
        s, log, sc = self.s, self.log, self.scenarios[k]
        kept = min(count, log.events.shape[1])
        rows, vals = log.events[k, :kept, :4].copy(), log.ev_val[k, :kept].copy()
        if self.trace:
            # Given poses: the scenario's controller never drove them.
            keep = rows[:, 1] != int(EventKind.NON_FINITE_FORCE)
            rows, vals = rows[keep], vals[keep]
        elif sc.sim.engine == "robotarium":
            # rps's own checks decide these kinds there (see robotarium_engine).
            keep = ~np.isin(rows[:, 1], _RPS_KINDS)
            rows, vals = rows[keep], vals[keep]
        traces = {}
        if self.wk.record:
            for name, arr in zip(_TRACE_NAMES, self.tr, strict=True):
                traces[name] = arr[k, : t_end + 1].copy()
            if t_end >= 1:
                traces["mode"][0] = traces["mode"][1]
                traces["targets"][0] = traces["targets"][1]
        return SimResult(
            scenario=sc, steps_run=t_end, dt=sc.sim.dt, startup_steps=sc.sim.startup_steps,
            filter=sc.sim.filter, event_table=(rows, vals, tuple(self.filter_events[k])),
            min_barrier=self.ch.min_barrier[k, : t_end + 1].copy(),
            **_extrema(a),
            min_battery=tuple(Extremum(v, int(t), (i,)) for i, (v, t) in enumerate(minbatt)),
            fires_out_step=tuple(x if x >= 0 else None for x in out),
            final_battery=s.batt[k].copy(), final_intensity=s.inten[k].copy(),
            events_dropped=max(count - log.events.shape[1], 0),
            initial_poses=self.poses0[k].copy(), startup_targets=self.tb.stargets[k].copy(),
            engine="trace" if self.trace else sc.sim.engine, **traces)


_TRACE_NAMES = ("positions", "headings", "control_points", "battery", "fire_intensity", "mode",
                "targets")


def _drive_compiled(run: _Run, progress, *, certified: bool) -> None:
    """Whole episodes in the kernel: unfiltered, or with the Robotarium certificate's QP
    solved exactly inside it (Clarabel only where the compiled solve gives no verified answer,
    e.g. a state with some h < 0)."""
    s = run.s
    qw = None
    if certified:
        from apfcheck.cbf.compiled import qp_work

        b, n = s.batt.shape
        qw = (qp_work(n, b), np.zeros((b, n, 2)))
    while not s.done.all():
        run.grow()
        run.K.advance(run.tb, s, run.ch, run.log, run.wk, run.tr, qw)
        if s.need.any():
            run.reassign(s.need)
        run.report(progress)
        if qw is None or not s.fallback.any():
            continue
        run.filter_in_python(np.flatnonzero(s.fallback))
        # One step for the fallback scenarios only: the others are held as done.
        held = ~s.fallback & ~s.done
        s.done[held] = True
        run.apply()
        s.done[held] = False
        run.report(progress)


def _drive_filtered(run: _Run, progress) -> None:
    """A safety filter solved in Python: one QP per scenario and step between the phases."""
    s = run.s
    while not s.done.all():
        if not run.nominal():
            continue
        run.filter_in_python(np.flatnonzero(~s.done))
        run.apply()
        run.report(progress)


class _TraceMotion:
    """Motion read from recorded ``poses`` (S, N, 3) instead of integrated."""

    def __init__(self, poses: np.ndarray) -> None:
        self.poses = poses

    def __call__(self, u: np.ndarray, t: int, startup: bool) -> np.ndarray:
        return self.poses[t + 1]

    def finish(self, t: int) -> None:
        pass


class _RpsMotion:
    """rps's Robotarium moving the single scenario of a run (see
    :mod:`apfcheck.sim.robotarium_engine`); its events go to the run's filter events."""

    def __init__(self, run: _Run) -> None:
        from apfcheck.sim.robotarium_engine import RobotariumStepper

        self.stepper = RobotariumStepper(run.scenarios[0], run.poses0[0], run.tb.stargets[0])
        self.extra = run.filter_events[0]

    def __call__(self, u: np.ndarray, t: int, startup: bool) -> np.ndarray:
        dxi, bad = self.stepper.command(u, startup=startup)
        if bad is not None:
            self.extra.append(Event(t + 1, "filter", tuple(range(u.shape[0])),
                                    {"status": bad}))
        errors = self.stepper.step(dxi)
        self.extra.extend(self.stepper.events(errors, t, t + 1))
        return self.stepper.poses

    def finish(self, t: int) -> None:
        # rps checks the state it steps from; the final state gets the same check.
        self.extra.extend(self.stepper.events(self.stepper.check(), t, t))


def _drive_external(run: _Run, motion) -> None:
    """Run the single scenario of ``run`` with ``motion(u, t, startup)`` giving the next poses
    (N, 3): the kernels keep the books (targets, battery, dock, fires, checks) while the
    motion is not theirs."""
    s, par = run.s, run.tb.par
    par[0, P.EXTERNAL_MOTION] = 1.0
    while not s.done[0]:
        # The nominal phase sets targets and modes, leaves the step's starting control points
        # in s.cps (pre-step zone tests) and the nominal velocities in s.u.
        if not run.nominal():
            continue
        t = int(s.step[0])
        poses = motion(s.u[0], t, t < par[0, P.STARTUP_STEPS])
        s.u[0] = s.pos[0]  # external motion: the previous centres (the distance cost)
        s.pos[0] = poses[:, :2]
        s.head[0] = poses[:, 2]
        run.apply()
    motion.finish(int(s.step[0]))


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


def _extrema(a: list[float]) -> dict[str, Extremum]:
    """The five geometric extrema of one row of ``Checks.acc``."""
    c = cols
    return {
        "min_robot_distance": Extremum(a[c.A_PAIR], int(a[c.A_PAIR_T]), _pair(a, c.A_PAIR_I)),
        "min_tree_distance": Extremum(a[c.A_TREE], int(a[c.A_TREE_T]), _one(a, c.A_TREE_I),
                                      int(a[c.A_TREE_M]) if a[c.A_TREE_T] >= 0 else -1),
        "min_tree_gap": Extremum(a[c.A_GAP], int(a[c.A_GAP_T]), _one(a, c.A_GAP_I),
                                 int(a[c.A_GAP_M]) if a[c.A_GAP_T] >= 0 else -1),
        "min_arena_margin": Extremum(a[c.A_ARENA], int(a[c.A_ARENA_T]), _one(a, c.A_ARENA_I)),
        "min_collision_gap": Extremum(a[c.A_COLL], int(a[c.A_COLL_T]), _pair(a, c.A_COLL_I)),
    }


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
