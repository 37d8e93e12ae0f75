"""Odd and oversized scenario files end to end: exit 4, one line, no traceback, nothing hangs.

Each runs through ``python -m apfcheck.cli``.
"""

import os
import subprocess
import sys

import pytest

from apfcheck.scenario import limits

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 3600


def cli(*args, cwd, timeout=HANG_S):
    return subprocess.run([sys.executable, "-m", "apfcheck.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, "COLUMNS": "120"})


def one_error_line(proc) -> str:
    assert proc.returncode == 4, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("apfcheck: error: ") and "Traceback" not in proc.stderr
    return lines[0]


@pytest.mark.parametrize("content, expect", [
    ('name = "a"\n[sim]\nsteps = ' + "7" * 5000 + "\n", "4300 digits"),             # defect 1
    ('name = "a"\n' + "a" + ".a" * 100_000 + " = 1\n", "MAX_KEY_PARTS"),             # defect 2
    ('name = "a"\n[' + "a" + ".a" * 100_000 + "]\n", "MAX_KEY_PARTS"),               # defect 2
    ('name = "a"\n' + "k" * 100_000 + " = 1\n", "truncated"),                        # minor
    ('name = "a"\n"" = 1\n', 'empty key ""'),                                        # minor
    ('name = "fire\\u001b[2J\\u0007\\r"\n', "control character"),                   # minor
])
def test_odd_file_is_exit_4_with_one_line(tmp_path, content, expect):
    path = tmp_path / "odd.toml"
    path.write_text(content)
    line = one_error_line(cli("scenario", "check", str(path), cwd=tmp_path, timeout=HANG_S))
    assert expect in line
    assert "\x1b" not in line and "\x07" not in line and len(line) < 400


@pytest.mark.parametrize("special", ["/dev/zero", "fifo", "folder"])
def test_special_file_is_exit_4_without_blocking(tmp_path, special):
    if special == "fifo":
        os.mkfifo(tmp_path / "fifo")
        target = str(tmp_path / "fifo")
    elif special == "folder":
        target = str(tmp_path)
    else:
        target = special
    # Before: /dev/zero read until memory ran out and a FIFO blocked forever (timeout here).
    line = one_error_line(cli("scenario", "check", target, cwd=tmp_path, timeout=HANG_S))
    assert "scenario:" in line


def test_bom_file_is_accepted(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b'\xef\xbb\xbfname = "bom"\n')
    proc = cli("scenario", "check", str(path), cwd=tmp_path)
    assert proc.returncode == 0 and proc.stdout.startswith("ok: bom"), proc.stderr


def test_start_on_a_pole_is_exit_4(tmp_path):
    # Defect 10: a robot exactly touching a tree under distance = "surface" passed validation.
    path = tmp_path / "pole.toml"
    path.write_text('name = "pole"\n[potential]\ndistance = "surface"\n'
                    '[[trees]]\ncenter = [0.0, 0.0]\nradius = 0.0625\n[[fires]]\n'
                    'center = [0.5, 0.5]\n[robots]\ncount = 1\nbattery = [80.0]\n'
                    'radius = 0.0625\npositions = [[0.125, 0.0]]\n')
    line = one_error_line(cli("scenario", "check", str(path), cwd=tmp_path))
    assert "robots.positions[0]" in line and "touches trees[0]" in line


def test_simulate_over_budget_is_refused_unless_forced(tmp_path):
    # Defect 5: 10,000 robots x 10^7 steps died of MemoryError (exit 3); now refused up front.
    path = tmp_path / "long.toml"
    path.write_text('name = "long"\n[robots]\ncount = 200\nradius = 0.01\nbattery = ['
                    + ", ".join(["50.0"] * 200) + ']\n[sim]\nsteps = 10000000\n')
    line = one_error_line(cli("simulate", "--scenario", str(path), cwd=tmp_path))
    assert "SIM_WORK_BUDGET" in line and "--force" in line
    proc = cli("simulate", "--help", cwd=tmp_path)
    assert "--force" in proc.stdout


def test_verify_with_too_many_trees_is_refused_up_front_and_force_runs_it(tmp_path):
    # A file of 30,000 trees would run for minutes; over MAX_VERIFY_REPELLERS it is refused.
    n = limits.MAX_VERIFY_REPELLERS + 1
    trees = "".join(f"[[trees]]\ncenter = [{-0.95 + 1.9 * k / n:.6f}, 0.3]\nradius = 0.001\n"
                    for k in range(n))
    path = tmp_path / "forest.toml"
    path.write_text('name = "forest"\n[[fires]]\ncenter = [0.5, 0.5]\n' + trees)
    line = one_error_line(cli("verify", "--scenario", str(path), "--out", str(tmp_path / "r"),
                              cwd=tmp_path))
    assert "MAX_VERIFY_REPELLERS" in line and "--force" in line
    assert not (tmp_path / "r").exists()
    proc = cli("verify", "--scenario", str(path), "--out", str(tmp_path / "r"), "--format",
               "json", "--claims-id", "eq19.attractive-gradient", "--force", cwd=tmp_path,
               timeout=HANG_S)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "r" / "report.json").exists()
