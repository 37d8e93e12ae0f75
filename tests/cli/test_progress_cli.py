"""End to end: progress lines off a terminal, falsify bounds shown and settable, simulate flags."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import time

import pytest

from apfcheck.cli import run
from apfcheck.scenario import dumps_scenario, load_scenario


def _apfcheck(*args: str, interval: str = "0", timeout: float = 300):
    env = {**os.environ, "APFCHECK_PROGRESS_INTERVAL": interval}
    env.pop("APFCHECK_PROGRESS", None)
    return subprocess.run([sys.executable, "-m", "apfcheck.cli", *args], capture_output=True,
                          text=True, timeout=timeout, env=env)


def test_simulate_prints_plain_progress_lines_on_a_pipe():
    # With the CBF filter the loop steps from Python, so progress comes every step.
    proc = _apfcheck("simulate", "-s", "paper", "--steps", "30", "--filter", "cbf")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert lines and all(line.startswith("apfcheck: simulate paper: ") for line in lines)
    assert any("/30 steps" in line and "ETA" in line for line in lines)
    assert lines[-1].endswith("(finished)")
    # Progress goes to stderr only: stdout is the summary.
    assert "apfcheck: simulate" not in proc.stdout


def test_short_runs_stay_quiet_with_the_default_interval():
    # "Short" means shorter than the interval, which the wall clock decides: on a loaded
    # machine (the suite runs on both cores) a 30-step run can outlast 10 s, and then plain
    # progress lines are the documented output, never anything else.
    start = time.monotonic()
    proc = _apfcheck("simulate", "-s", "paper", "--steps", "30", interval="10")
    elapsed = time.monotonic() - start
    assert proc.returncode == 0, proc.stderr
    if elapsed < 10:
        assert proc.stderr == ""
    else:
        assert all(line.startswith("apfcheck: simulate paper: ")
                   for line in proc.stderr.splitlines()), proc.stderr


def test_falsify_shows_property_bounds_and_progress(tmp_path):
    s = load_scenario("paper")
    bad = tmp_path / "bad.toml"
    bad.write_text(dumps_scenario(dataclasses.replace(s, sim=dataclasses.replace(s.sim, dt=6.0))))
    proc = _apfcheck("falsify", "-p", "tree_entry", "-s", str(bad), "--examples", "10",
                     "--steps", "30", "--vary", "starts,gains", "--gain-bounds", "k_rep=0.2:0.4",
                     "--out", str(tmp_path / "cx"))
    assert proc.returncode == 0, proc.stderr
    assert "violated when margin < 0" in proc.stdout
    assert "gain bounds: k_att in [0.5, 2], k_rep in [0.2, 0.4]" in proc.stdout
    assert "best margin so far" in proc.stderr and "/10 examples" in proc.stderr
    toml = (tmp_path / "cx" / "counterexample-tree_entry.toml").read_text()
    assert "k_rep in [0.2, 0.4]" in toml


def test_battery_property_says_it_is_violated_at_zero(capsys, tmp_path):
    assert run(["falsify", "-p", "battery", "-s", "paper", "--examples", "1", "--steps", "2",
                "--out", str(tmp_path)]) == 0
    assert "violated when margin <= 0" in capsys.readouterr().out


@pytest.mark.parametrize("args, needle", [
    (["--vary", "gains", "--gain-bounds", "k_rep=0:1"], "k_rep"),
    (["--vary", "gains", "--gain-bounds", "k_rep"], "--gain-bounds"),
    (["--vary", "gains", "--gain-bounds", "rho0=0.1:0.2"], "rho0"),
    (["--vary", "starts", "--gain-bounds", "k_rep=0.1:0.2"], "--vary gains"),
])
def test_bad_gain_bounds_exit_4(args, needle, capsys):
    assert run(["falsify", "-p", "tree_entry", "-s", "paper", *args]) == 4
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err


def test_simulate_flags_low_start_and_depletion(tmp_path, capsys):
    path = tmp_path / "low.toml"
    path.write_text('name = "low"\n[robots]\ncount = 2\nbattery = [90.0, 0.1]\n'
                    "positions = [[-0.1, -0.6], [-0.8, 0.5]]\n[[fires]]\ncenter = [-0.7, 0.6]\n"
                    "[sim]\nsteps = 50\n")
    assert run(["simulate", "-s", str(path)]) == 0
    out = capsys.readouterr().out
    assert "warning: robot 2 starts below the low threshold (0.1 < 25) and DEPLETED at step" in out


def test_equilibria_reports_the_settled_share_of_the_arena():
    proc = _apfcheck("equilibria", "--scenario", "paper-code", "--goal", "fire:2")
    assert proc.returncode == 0, proc.stderr
    shares = [int(line.split(": ")[2].split("%")[0]) for line in proc.stderr.splitlines()]
    assert shares and shares == sorted(shares) and shares[-1] == 100
    assert "boxes" in proc.stderr


def test_verify_prints_plain_progress_lines_on_a_pipe(tmp_path):
    proc = _apfcheck("verify", "-s", "paper", "--claims-id", "eq7.repulsive-gradient",
                     "--claims-id", "eq19.attractive-gradient", "--format", "json",
                     "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("apfcheck: verify: ")]
    assert any("/2 checks" in ln and "@ paper" in ln for ln in lines)
    assert lines[-1].endswith("(finished)")
