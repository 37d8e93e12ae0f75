"""Recorded trajectories (apfcheck.sim.recorded): reading npz/CSV/Parquet, scoring with the
scenario's rules, and the script's own scoring rules in the kernels and the reference stepper.

``tests/data/script_trace.npz`` is one logged run of the published script (docs/monitor.md):
scored with ``paper-code``'s rules it must give the script's own events, batteries and fire
intensities, bit for bit.
"""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import numpy as np
import pytest

from apfcheck.errors import InvalidTrace
from apfcheck.replay.reference import reference_run
from apfcheck.scenario import load_scenario, loads_scenario
from apfcheck.sim import simulate
from apfcheck.sim.recorded import Trajectory, read_trajectory, score_trajectory

TRACE = Path(__file__).resolve().parents[2] / "data" / "script_trace.npz"
#: The script's events as it logged them: (main-loop iteration from 0, kind, robot or fire).
SCRIPT_EVENTS = [(641, "fire_out", 0), (1200, "low_battery", 3), (1425, "recharge", 3),
                 (1605, "fire_out", 1), (2274, "fire_out", 2)]
CODE = load_scenario("paper-code")


def _events(result):
    return [(e.step - 1, e.kind, e.detail["fire"] if e.kind == "fire_out" else e.robots[0])
            for e in result.events]


def _rules(s, *, burn=None, zone=None, order=None):
    return dataclasses.replace(
        s, fire=dataclasses.replace(s.fire, burn=burn or s.fire.burn),
        sim=dataclasses.replace(s.sim, zone_test=zone or s.sim.zone_test),
        energy=dataclasses.replace(s.energy, recharge_order=order or s.energy.recharge_order))


@pytest.fixture(scope="module")
def script():
    return read_trajectory(TRACE)


@pytest.fixture(scope="module")
def scored(script):
    return score_trajectory(CODE, script, record=True)


def test_the_script_trace_scored_with_paper_code_gives_the_scripts_events(scored):
    assert _events(scored) == SCRIPT_EVENTS


def test_batteries_and_intensities_are_the_scripts_bit_for_bit(scored):
    with np.load(TRACE) as z:
        battery, intensity = z["battery_post"], z["fire_status_post"]
    assert np.array_equal(scored.battery[1:], battery)
    assert np.array_equal(scored.fire_intensity[1:], intensity)


@pytest.mark.parametrize("reverted", [{"burn": "every"}, {"zone": "post-step"},
                                      {"order": "before-fires"}])
def test_each_of_the_three_rules_is_needed(script, reverted):
    # One rule put back to the paper's reading and the script's events are no longer met.
    assert _events(score_trajectory(_rules(CODE, **reverted), script)) != SCRIPT_EVENTS


def test_the_paper_rules_put_the_scripts_fire_2_out_49_steps_early(script):
    r = score_trajectory(_rules(CODE, burn="every", zone="post-step", order="before-fires"),
                         script)
    assert r.fires_out_step[1] - 1 == 1605 - 49


def test_npz_layout_and_poses_post(script):
    with np.load(TRACE) as z:
        pre, post = z["poses"], z["poses_post"]
    assert script.steps == len(pre) and script.robots == 5
    assert np.array_equal(script.poses[:-1], pre.transpose(0, 2, 1))
    assert np.array_equal(script.poses[-1], post[-1].T)


def _long_rows(poses: np.ndarray) -> list[tuple]:
    values = poses.tolist()  # Python floats: repr() round-trips them exactly
    return [(k, i, *values[k][i]) for k in range(len(poses)) for i in range(poses.shape[1])]


def test_csv_and_parquet_forms_give_the_same_trajectory(script, tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = _long_rows(script.poses)
    csv = tmp_path / "run.csv"
    # Shuffled rows and repr floats: order does not matter and values survive exactly.
    order = np.random.default_rng(0).permutation(len(rows))
    csv.write_text("step,robot,x,y,theta\n" + "".join(
        f"{rows[j][0]},{rows[j][1]},{rows[j][2]!r},{rows[j][3]!r},{rows[j][4]!r}\n"
        for j in order), encoding="utf-8")
    parquet = tmp_path / "run.parquet"
    cols = list(zip(*rows, strict=True))
    pq.write_table(pa.table({"step": pa.array(cols[0], pa.int64()),
                             "robot": pa.array(cols[1], pa.int32()), "x": cols[2],
                             "y": cols[3], "theta": cols[4]}), parquet)
    for path in (csv, parquet):
        other = read_trajectory(path)
        assert np.array_equal(other.poses, script.poses), path.suffix


def test_startup_steps_draw_no_battery_and_burn_no_fire(script):
    short = Trajectory(script.poses[:40])
    r = score_trajectory(CODE, short, startup_steps=10, record=True)
    assert np.array_equal(r.battery[10], r.battery[0])
    assert r.battery[11][0] < r.battery[10][0]
    assert r.steps_run == 39


def test_single_integrator_traces_need_no_heading(tmp_path):
    f = tmp_path / "si.csv"
    f.write_text("step,robot,x,y\n" + "".join(
        f"{k},{i},{-0.6 + 0.3 * i},{-0.5}\n" for k in range(4) for i in range(5)),
        encoding="utf-8")
    tr = read_trajectory(f)
    assert not tr.has_heading
    r = score_trajectory(load_scenario("paper"), tr)
    assert r.steps_run == 3


# Bad input: one InvalidTrace naming the field ------------------------------------------------

def _file(folder, name, data):
    path = folder / name
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data, encoding="utf-8")
    return path


def _npz(tmp_path, **arrays):
    f = tmp_path / "t.npz"
    np.savez(f, **arrays)
    return f


@pytest.mark.parametrize(("make", "field", "words"), [
    (lambda d: d / "none.npz", "trace", "no such file"),
    (lambda d: (d / "dir.npz").mkdir() or d / "dir.npz", "trace", "not a regular file"),
    (lambda d: np.save(d / "bare.npy", np.zeros((3, 3, 5))) or _file(
        d, "bare.npz", (d / "bare.npy").read_bytes()), "trace", "not an npz archive"),
    (lambda d: _file(d, "x.txt", "1"), "trace", ".csv"),
    (lambda d: _file(d, "x.npz", b"not a zip"), "trace",
     "not an npz archive"),
    (lambda d: _npz(d, other=np.zeros((3, 3, 5))), "poses", "missing array"),
    (lambda d: _npz(d, poses=np.zeros((3, 4, 5))), "poses", "expected shape"),
    (lambda d: _npz(d, poses=np.array([[["a"] * 5] * 3] * 3)), "poses", "expected numbers"),
    (lambda d: _npz(d, poses=np.full((3, 3, 5), np.nan)), "poses[0, 0, 0]", "finite"),
    (lambda d: _npz(d, poses=np.zeros((1, 3, 5))), "poses", "at least 2 states"),
    (lambda d: _npz(d, poses=np.zeros((3, 3, 5)), poses_post=np.ones((3, 3, 5))),
     "poses_post[0]", "differs from poses[1]"),
    (lambda d: _file(d, "c.csv", "step,robot,x\n0,0,1\n"), "y",
     "missing column"),
    (lambda d: _file(d, "c.csv", "step,robot,x,y\n0,0,1,abc\n"),
     "y (line 2)", "'abc'"),
    (lambda d: _file(d, "c.csv", "step,robot,x,y\n0,0,1,1\n0,0,1,1\n"),
     "step", "more than once"),
    (lambda d: _file(d, "c.csv", "step,robot,x,y\n0,0,1,1\n0,1,1,1\n1,1,1,1\n"), "step",
     "no row for robot 0"),
    (lambda d: _file(d, "c.csv", "step,robot,x,y\n0,0.5,1,1\n"),
     "robot (line 2)", "integer"),
    (lambda d: _file(d, "c.csv", ""), "trace", "empty CSV"),
    (lambda d: _file(d, "c.csv", "step,robot,x,y\n0,0,1\n"),
     "line 2", "expected 4 fields"),
])
def test_bad_files_name_the_field(tmp_path, make, field, words):
    with pytest.raises(InvalidTrace) as err:
        read_trajectory(make(tmp_path))
    assert err.value.field == field
    assert words in str(err.value)
    assert "\n" not in str(err.value)


def test_a_pickled_npz_is_refused_without_running_it(tmp_path):
    f = tmp_path / "p.npz"
    np.savez(f, poses=np.array([object()], dtype=object))
    with pytest.raises(InvalidTrace, match="pickled objects, which are never loaded"):
        read_trajectory(f)


def test_a_trace_that_does_not_fit_the_scenario_is_refused(script, tmp_path):
    with pytest.raises(InvalidTrace, match=r"4 robots per state, but the scenario has "
                                           r"robots\.count = 5"):
        score_trajectory(CODE, Trajectory(script.poses[:, :4]))
    f = tmp_path / "no_heading.npz"
    np.savez(f, poses=np.zeros((3, 2, 5)))
    with pytest.raises(InvalidTrace, match=r"theta: missing: robots\.dynamics is 'unicycle'"):
        score_trajectory(CODE, read_trajectory(f))
    with pytest.raises(InvalidTrace, match="startup_steps: expected fewer than the 2"):
        score_trajectory(CODE, Trajectory(script.poses[:3]), startup_steps=2)


# The rules in the kernels and in the reference stepper --------------------------------------

#: Two overlapping fire zones on the robots' way to fire 1, a robot about to run low next to
#: the dock, and the freeze: each of the three rules moves some event.
RULES_TOML = '''
name = "rules"
[potential]
robots_repel = false
[[fires]]
center = [0.0, 0.0]
intensity = 0.05
[[fires]]
center = [0.25, 0.0]
intensity = 0.05
[robots]
count = 3
battery = [90.0, 90.0, 25.02]
positions = [[0.12, 0.45], [0.12, -0.45], [0.8, -0.65]]
[fire]
pause_when_any_low = true
burn = "{burn}"
[energy]
recharge_order = "{order}"
[sim]
steps = 80
allocation = "fixed-order"
zone_test = "{zone}"
'''


def test_kernels_and_reference_stepper_apply_the_same_rules():
    outcomes = set()
    for burn, zone, order in itertools.product(("every", "current"), ("post-step", "pre-step"),
                                               ("before-fires", "after-fires")):
        s = loads_scenario(RULES_TOML.format(burn=burn, zone=zone, order=order))
        r, ref = simulate(s), reference_run(s)
        assert np.array_equal(r.fire_intensity, ref.intensity), (burn, zone, order)
        assert np.array_equal(r.battery, ref.battery), (burn, zone, order)
        outcomes.add((r.fires_out_step, tuple((e.kind, e.step) for e in r.events)))
    assert len(outcomes) >= 6  # the rules are not dead keys


def test_the_paper_preset_keeps_the_texts_rules():
    s = load_scenario("paper")
    assert (s.fire.burn, s.sim.zone_test, s.energy.recharge_order) == (
        "every", "post-step", "before-fires")
    assert s.robots.wheel_round_trip is True


@pytest.mark.parametrize("name", ["paper", "paper-code"])
def test_a_simulated_run_scored_as_a_recording_keeps_its_own_books(name):
    # The monitor is the simulator's bookkeeping with the motion read instead of integrated:
    # on the simulator's own trajectory it must find the same events, batteries and fires.
    s = load_scenario(name)
    from apfcheck.sim import with_overrides

    s = with_overrides(s, steps=900 if name == "paper" else 1700)  # past recharge, fire 2
    r = simulate(s, record=True)
    poses = np.concatenate([r.positions, r.headings[:, :, None]], axis=2)
    got = score_trajectory(s, Trajectory(poses), startup_steps=s.sim.startup_steps,
                           record=True)
    own = {"wheel", "non_finite_force", "filter"}  # made by the motion or the controller
    assert [e for e in got.events if e.kind not in own] == \
        [e for e in r.events if e.kind not in own]
    assert np.array_equal(got.battery, r.battery)
    assert np.array_equal(got.fire_intensity, r.fire_intensity)
    assert got.fires_out_step == r.fires_out_step
