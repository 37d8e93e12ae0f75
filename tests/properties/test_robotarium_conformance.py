"""Conformance with the Robotarium simulator (package rps), in two layers.

Step level: on Hypothesis-drawn states, apfcheck's start-up controller, velocity clip,
SI-to-unicycle mapping, step and Robotarium filter agree with rps's own functions, and the APF
force with a direct transcription of the script's formula, to 1e-6 (most to the last bits).
Episode level: ``paper-code`` on both engines from the same start.

rps's barrier solves its QP with cvxopt at a relative tolerance of 1e-2; where an answer must be
compared with apfcheck's exact solve, the test tightens cvxopt's options (after importing rps,
which sets its loose ones on import) and restores them afterwards.

In CI (``CI=true``) these tests fail when rps is missing instead of skipping.
"""

from __future__ import annotations

import contextlib
import dataclasses

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from suite_helpers import require_rps

from apfcheck.cbf import robotarium_certificate
from apfcheck.scenario import load_scenario
from apfcheck.sim import kernels as K
from apfcheck.sim import simulate
from apfcheck.sim.dynamics import control_points, si_to_unicycle
from apfcheck.sim.loop import new_records
from apfcheck.sim.script_start import script_start
from apfcheck.sim.state import build_batch

require_rps()

import rps.utilities.barrier_certificates as rps_barriers  # noqa: E402
from cvxopt import solvers  # noqa: E402
from rps.robotarium import Robotarium  # noqa: E402
from rps.utilities.controllers import create_si_position_controller  # noqa: E402
from rps.utilities.transformations import create_si_to_uni_mapping  # noqa: E402

CODE = load_scenario("paper-code")
TIGHT = {"reltol": 1e-11, "abstol": 1e-11, "feastol": 1e-11, "maxiters": 200}
#: Event-step tolerance when the two engines differ only by rounding (rps's QP tightened).
#: The closed loop is sensitive to rounding: the two Robotarium versions, which differ only in
#: last digits, put the script's fires out 3 to 6 steps apart; under the script's own scoring
#: rules (only the current fire burns, zones tested before the step) moving one start
#: coordinate of paper-code by one ulp (16 such runs of the apfcheck engine) moves the
#: fire-out steps by -15 to +3 and the recharge by -2 to 0, and a rounding-level change to
#: the script itself (its 0.1 clip as u * (0.1 / n)) moves its own fire-out steps by 15 to 25.
#: 25 steps covers that band.
ROUNDING_STEPS = 25
#: With rps's own loose cvxopt solve (relative gap 1e-2) u differs from the exact optimum by
#: up to ~1e-4 m/s per step, far more than rounding; measured apart by 0, 27 and 14 steps for
#: the three fires.  The coarse check keeps the order and structure, and 40 steps.
LOOSE_STEPS = 40


@contextlib.contextmanager
def tight_cvxopt():
    saved = dict(solvers.options)
    solvers.options.update(TIGHT)
    try:
        yield
    finally:
        solvers.options.clear()
        solvers.options.update(saved)


def test_tight_cvxopt_restores_the_options():
    before = dict(solvers.options)
    with tight_cvxopt():
        assert solvers.options["reltol"] == TIGHT["reltol"]
    assert dict(solvers.options) == before
    assert before["reltol"] == 1e-2  # rps's own setting, in place again


# ------------------------------------------------------------------------------------------
# Step level

coord = st.floats(-1.0, 1.0, allow_nan=False)
angle = st.floats(-np.pi, np.pi, allow_nan=False)
poses5 = st.lists(st.tuples(coord, coord, angle), min_size=5, max_size=5).map(np.array)
points5 = st.lists(st.tuples(coord, coord), min_size=5, max_size=5).map(np.array)
vel = st.floats(-0.3, 0.3, allow_nan=False)
vels5 = st.lists(st.tuples(vel, vel), min_size=5, max_size=5).map(np.array)

SI_TO_UNI, UNI_TO_SI = create_si_to_uni_mapping(projection_distance=0.05,
                                                angular_velocity_limit=np.pi)
POSITION_CONTROLLER = create_si_position_controller()
CERT = rps_barriers.create_single_integrator_barrier_certificate()


def _nominal(s, poses, *, t, targets=None):
    """The kernels' nominal velocities (N, 2) at ``poses`` and trace index ``t``."""
    if targets is not None:
        s = dataclasses.replace(s, sim=dataclasses.replace(
            s.sim, startup_targets=tuple(map(tuple, targets.tolist()))))
    b = build_batch([s])
    b.positions[0] = poses[:, :2]
    b.headings[0] = poses[:, 2]
    tb, sv, ch, log, wk, _ = new_records(b, events=64)
    sv.step[0] = t
    K.nominal_all(tb, sv, ch, log, wk)
    return sv.u[0]


@given(poses5, points5)
def test_startup_controller_is_rps_si_position_controller(poses, targets):
    unfiltered = dataclasses.replace(CODE, sim=dataclasses.replace(CODE.sim, filter="none"))
    filtered = CODE
    xi = UNI_TO_SI(poses.T)
    want = POSITION_CONTROLLER(xi, targets.T.copy()).T
    # With a filter the kernels hand over the controller's output (0.15); without one they
    # apply the 0.1 clip too, as the script's loop does between its barriers.
    got = _nominal(filtered, poses, t=0, targets=targets)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
    n = np.linalg.norm(want, axis=1)
    clipped = want.copy()
    clipped[n > 0.1] *= (0.1 / n[n > 0.1])[:, None]
    np.testing.assert_allclose(_nominal(unfiltered, poses, t=0, targets=targets), clipped,
                               rtol=0, atol=1e-15)


def _script_force(s, p, goal):
    # REFERENCE: -k_att (q - goal) + sum k_rep (1/rho - 1/rho0) / rho^2 (q - c)/rho, rho < rho0,
    # over trees and fires at 0.2 and fires again at 0.21; then scaled to norm 0.1.
    pot = s.potential
    f = -pot.k_att * (p - goal)
    reps = [(t.center, pot.rho0) for t in s.trees] + [(fi.center, r0) for r0 in pot.fire_rho0
                                                      for fi in s.fires]
    for c, r0 in reps:
        d = p - np.asarray(c)
        rho = np.linalg.norm(d)
        if 0 < rho < r0:
            f = f + pot.k_rep * (1 / rho - 1 / r0) / rho**2 * d / rho
    n = np.linalg.norm(f)
    return f * (s.robots.max_speed / n) if n > s.robots.max_speed else f


@given(poses5)
def test_main_loop_force_is_the_scripts_formula(poses):
    t = CODE.sim.startup_steps
    got = _nominal(CODE, poses, t=t)
    p = UNI_TO_SI(poses.T).T
    goal = np.asarray(CODE.fires[0].center)  # every robot above 25 targets fire 1 first
    for i in range(5):
        np.testing.assert_allclose(got[i], _script_force(CODE, p[i], goal), rtol=0, atol=1e-9)


@given(poses5, vels5)
def test_si_to_unicycle_is_rps_mapping(poses, u):
    want = SI_TO_UNI(u.T.copy(), poses.T.copy())
    v, w = si_to_unicycle(u, poses[:, 2], projection_distance=0.05, max_angular_speed=np.pi)
    np.testing.assert_allclose(v, want[0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(w, want[1], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(control_points(poses[:, :2], poses[:, 2],
                                                 projection_distance=0.05),
                                  UNI_TO_SI(poses.T).T)


@given(poses5, vels5)
def test_kernel_step_is_rps_step_with_the_wheel_round_trip(poses, u):
    # One unfiltered main-loop step of the kernels vs rps: si_to_uni_dyn, set_velocities,
    # the wheel round trip, Euler.
    s = dataclasses.replace(CODE, sim=dataclasses.replace(CODE.sim, filter="none",
                                                          startup_steps=0))
    b = build_batch([s])
    b.positions[0] = poses[:, :2]
    b.headings[0] = poses[:, 2]
    tb, sv, ch, log, wk, tr = new_records(b, events=64)
    sv.u[0] = u
    K.apply_all(tb, sv, ch, log, wk, tr)
    r = Robotarium(number_of_robots=5, show_figure=False, sim_in_real_time=False,
                   initial_conditions=poses.T.copy())
    r.get_poses()
    dxu = SI_TO_UNI(u.T.copy(), r.poses)
    r.set_velocities(np.arange(5), dxu.copy())
    r.velocities = dxu  # the script's Robotarium: no |v|, |w| limit in set_velocities
    dxdd = r._uni_to_diff(r.velocities)
    over = np.abs(dxdd) > r.max_wheel_velocity
    dxdd[over] = r.max_wheel_velocity * np.sign(dxdd[over])
    r.velocities = r._diff_to_uni(dxdd)
    r.step()
    np.testing.assert_allclose(b.positions[0], r.poses[:2].T, rtol=0, atol=1e-15)
    dth = np.angle(np.exp(1j * (b.headings[0] - r.poses[2])))
    np.testing.assert_allclose(dth, 0, rtol=0, atol=1e-12)


jitter = st.floats(-0.03, 0.03, allow_nan=False)
#: Five robots in a row 0.19 to 0.31 apart: the barrier rows bind often, and every pair is
#: outside the safety radius 0.17 (where rps's QP is posed as the script poses it).
crowded = st.lists(st.tuples(jitter, jitter), min_size=5, max_size=5).map(
    lambda js: np.array([[-0.5 + 0.25 * i + dx, dy] for i, (dx, dy) in enumerate(js)]))


@contextlib.contextmanager
def cvxopt_statuses():
    """Record the status of every cvxopt solve rps makes (its own code discards it)."""
    seen = []
    original = rps_barriers.qp

    def qp(*args, **kwargs):
        out = original(*args, **kwargs)
        seen.append(out["status"])
        return out

    rps_barriers.qp = qp
    try:
        yield seen
    finally:
        rps_barriers.qp = original


def _compare_filters(x, u):
    mine = robotarium_certificate(x, u)
    assert mine.status == "optimal", mine.status
    with tight_cvxopt(), cvxopt_statuses() as seen:
        theirs = CERT(u.T.copy(), x.T.copy()).T
    assert seen == ["optimal"], seen
    np.testing.assert_allclose(mine.u, theirs, rtol=0, atol=1e-6)
    return mine


@settings(deadline=None)
@given(crowded, vels5)
def test_robotarium_filter_matches_rps_certificate_on_crowded_states(x, u):
    _compare_filters(x, u)


@settings(deadline=None)
@given(points5, vels5)
def test_robotarium_filter_matches_rps_certificate_anywhere_safe(x, u):
    d = np.linalg.norm(x[:, None] - x[None], axis=2) + np.eye(5)
    assume(d.min() > 0.18)
    _compare_filters(x, u)


def test_some_crowded_state_makes_the_barrier_bind():
    # Guards the strategy above: it must reach states where the QP changes u.
    x = np.array([[-0.5 + 0.25 * i, 0.0] for i in range(5)])
    u = np.array([[0.2, 0.0], [-0.2, 0.0], [0.2, 0.0], [-0.2, 0.0], [0.0, 0.0]])
    mine = _compare_filters(x, u)
    assert np.max(np.abs(mine.u - u)) > 1e-3


# ------------------------------------------------------------------------------------------
# Episode level


@pytest.fixture(scope="module")
def engines():
    a = simulate(CODE, record=True)
    with tight_cvxopt():
        b = simulate(CODE, record=True, engine="robotarium")
    return a, b


def test_both_engines_start_from_the_script_start(engines):
    want = script_start().poses
    for r in engines:
        assert np.array_equal(r.initial_poses, want)
        assert np.array_equal(r.positions[0], want[:, :2])


def test_trajectories_agree_to_1e9_through_startup(engines):
    a, b = engines
    t = CODE.sim.startup_steps
    assert np.max(np.abs(a.positions[: t + 1] - b.positions[: t + 1])) <= 1e-9
    dth = np.angle(np.exp(1j * (a.headings[: t + 1] - b.headings[: t + 1])))
    assert np.max(np.abs(dth)) <= 1e-9


def _events(r, kind):
    return [(e.step, e.robots) for e in r.events_of(kind)]


def _close(xs, ys, tol):
    return len(xs) == len(ys) and all(
        rx == ry and abs(sx - sy) <= tol for (sx, rx), (sy, ry) in zip(xs, ys, strict=True))


def test_episode_events_agree_within_rounding_sensitivity(engines):
    a, b = engines
    fa, fb = a.fires_out_step, b.fires_out_step
    assert None not in fa and None not in fb
    assert all(abs(x - y) <= ROUNDING_STEPS for x, y in zip(fa, fb, strict=True)), (fa, fb)
    for kind in ("low_battery", "recharge"):
        assert _close(_events(a, kind), _events(b, kind), ROUNDING_STEPS), kind


def test_robotarium_errors_are_the_same(engines):
    a, b = engines
    for kind in ("collision", "boundary", "wheel"):
        assert [e.robots for e in a.events_of(kind)] == [e.robots for e in b.events_of(kind)]
        assert all(e.detail.get("source") == "rps" for e in b.events_of(kind))


def test_episode_with_rps_own_loose_solver_keeps_the_structure():
    a = simulate(CODE, record=False)
    b = simulate(CODE, record=False, engine="robotarium")
    fa, fb = a.fires_out_step, b.fires_out_step
    order = lambda fs: sorted(range(len(fs)), key=lambda k: fs[k])  # noqa: E731
    assert order(fa) == order(fb)
    assert all(abs(x - y) <= LOOSE_STEPS for x, y in zip(fa, fb, strict=True)), (fa, fb)
    for kind in ("low_battery", "recharge"):
        assert _close(_events(a, kind), _events(b, kind), LOOSE_STEPS), kind


def test_simulate_json_initial_poses_are_the_robotariums_seeded_draw(tmp_path, capsys):
    from apfcheck.cli import run

    saved = np.random.get_state()
    try:
        # The script's order: seed, trees, Robotarium(5) without initial conditions, targets.
        np.random.seed(42)
        np.random.uniform(0.4, -0.4, (2, 3))
        r = Robotarium(number_of_robots=5, show_figure=False, sim_in_real_time=False)
        targets = np.array([np.random.uniform(-1, 1, 5), np.random.uniform(-1, 1, 5)])
    finally:
        np.random.set_state(saved)
    out = tmp_path / "out.json"
    assert run(["simulate", "--scenario", "paper-code", "--steps", "1", "--filter", "none",
                "--json", str(out)]) == 0
    capsys.readouterr()
    import json

    summary = json.loads(out.read_text(encoding="utf-8"))
    assert summary["initial_poses"] == r.poses.T.tolist()
    assert summary["startup_targets"] == targets.T.tolist()
