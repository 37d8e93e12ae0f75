"""End-to-end: ``apfcheck simulate`` and ``apfcheck falsify``."""

import json
import subprocess
import sys

import pytest

from apfcheck.cli import run

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 3600


@pytest.fixture(scope="module")
def paper_code_summary(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "out.json"
    proc = subprocess.run([sys.executable, "-m", "apfcheck.cli", "simulate", "--scenario",
                           "paper-code", "--json", str(out)], capture_output=True, text=True,
                          timeout=HANG_S)
    assert proc.returncode == 0, proc.stderr
    return json.loads(out.read_text())


def test_paper_code_acceptance(paper_code_summary):
    s = paper_code_summary
    start = s["startup_steps"]
    assert s["filter"] == "robotarium" and start == 150
    out = s["fires_out_step"]
    # Fires go out in the order 1, 2, 3 within the 4000-step main loop.
    assert None not in out and out[0] < out[1] < out[2] <= start + 4000
    assert s["steps_run"] == out[2]
    # The robot that starts at 55 % (robot 4) drops below 25 % near main-loop step 1200 ...
    robot = s["robots"][3]
    (low,) = robot["low_battery_steps"]
    assert abs((low - start) - 1200) <= 5
    # ... and then recharges.
    assert robot["recharge_steps"] and robot["recharge_steps"][0] > low
    assert robot["min_battery"] < 25
    assert s["collisions"] == []
    assert s["boundary_violations"] == []
    assert s["monitors"]["collision"]["holds"]


def test_summary_replays_its_own_scenario(paper_code_summary, tmp_path):
    path = tmp_path / "replay.toml"
    path.write_text(paper_code_summary["scenario_toml"])
    out = tmp_path / "again.json"
    assert run(["simulate", "--scenario", str(path), "--json", str(out)]) == 0
    again = json.loads(out.read_text())
    for key in ("steps_run", "fires_out_step", "robots", "min_robot_distance",
                "min_tree_distance", "collisions"):
        assert again[key] == paper_code_summary[key]


def test_plot_and_steps(tmp_path):
    png = tmp_path / "t.png"
    assert run(["simulate", "--scenario", "paper", "--steps", "50", "--plot", str(png)]) == 0
    assert png.stat().st_size > 1000


@pytest.mark.parametrize("args, needle", [
    (["simulate", "--scenario", "nope"], "scenario"),
    (["simulate", "--scenario", "paper", "--filter", "magic"], "filter"),
    (["simulate", "--scenario", "paper", "--steps", "0"], "steps"),
    (["simulate", "--scenario", "paper", "--json", "/no/such/dir/x.json"], "--json"),
    (["falsify", "--property", "nope", "--scenario", "paper"], "--property"),
    (["falsify", "--property", "battery", "--scenario", "paper", "--vary", "x"], "--vary"),
])
def test_bad_input_exits_4(args, needle, capsys, tmp_path):
    assert run(args) == 4
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err


def test_falsify_writes_replayable_toml(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    import dataclasses

    from apfcheck.scenario import dumps_scenario, load_scenario

    s = load_scenario("paper")
    bad.write_text(dumps_scenario(dataclasses.replace(
        s, sim=dataclasses.replace(s.sim, dt=6.0))))
    out = tmp_path / "cx"
    assert run(["falsify", "--property", "tree_entry", "--scenario", str(bad), "--examples",
                "20", "--steps", "30", "--out", str(out)]) == 0
    toml = out / "counterexample-tree_entry.toml"
    assert toml.exists()
    js = tmp_path / "r.json"
    assert run(["simulate", "--scenario", str(toml), "--json", str(js)]) == 0
    assert not json.loads(js.read_text())["monitors"]["tree_entry"]["holds"]
