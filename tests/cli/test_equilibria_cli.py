"""End-to-end tests of ``apfcheck equilibria``."""

import json
import subprocess
import sys

from apfcheck.cli import run


def test_equilibria_writes_design_json_and_prints_table(tmp_path, capsys):
    out = tmp_path / "eq.json"
    assert run(["equilibria", "--scenario", "paper", "--goal", "dock", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "saddle" in text and "complete: true" in text
    d = json.loads(out.read_text())
    assert d["scenario"] == "paper" and d["goal"] == [0.9, -0.9]
    assert d["complete"] is True and d["index_sum"] == d["boundary_winding"] == -1
    assert sorted(cp["type"] for cp in d["critical_points"]) == ["minimum", "saddle", "saddle"]
    assert not list(tmp_path.glob(".*.tmp"))


def test_bad_goal_exits_4_with_one_line_and_writes_nothing(tmp_path):
    out = tmp_path / "eq.json"
    proc = subprocess.run([sys.executable, "-m", "apfcheck.cli", "equilibria", "--scenario",
                           "paper", "--goal", "fire:9", "--json", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 4
    assert proc.stderr.strip().count("\n") == 0 and "goal" in proc.stderr
    assert "fire:9" in proc.stderr and "Traceback" not in proc.stderr
    assert not out.exists()


def test_json_into_missing_directory_is_usage_error(tmp_path, capsys):
    target = tmp_path / "nope" / "eq.json"
    assert run(["equilibria", "--scenario", "paper", "--goal", "0.5,0.5", "--json",
                str(target)]) == 4
    assert "json" in capsys.readouterr().err


def test_xy_goal_and_help(capsys):
    assert run(["equilibria", "--help"]) == 0
    assert "--goal" in capsys.readouterr().out
