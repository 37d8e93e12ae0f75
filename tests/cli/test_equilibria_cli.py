"""End-to-end tests of ``apfcheck equilibria``."""

import json
import subprocess
import sys

from apfcheck.cli import run

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 3600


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
                          capture_output=True, text=True, timeout=HANG_S)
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


def test_navigation_function_at_kappa_10_is_complete_and_its_etas_are_sane(tmp_path):
    # kappa = 10 flattens the enclosures of grad U; on the scale-free map the paving completes
    # within the default budget, and the progress lines print no absurd ETA.
    import os
    import re
    from pathlib import Path

    example = Path(__file__).resolve().parents[2] / "examples" / "navigation-function"
    text = (example / "scenario.toml").read_text()
    assert "kappa = 2\n" in text
    scenario = tmp_path / "kappa10.toml"
    scenario.write_text(text.replace("kappa = 2\n", "kappa = 10\n"))
    out = tmp_path / "eq.json"
    env = {**os.environ, "APFCHECK_PROGRESS_INTERVAL": "0"}
    env.pop("APFCHECK_PROGRESS", None)
    proc = subprocess.run([sys.executable, "-m", "apfcheck.cli", "equilibria", "--scenario",
                           str(scenario), "--goal", "dock", "--json", str(out)],
                          capture_output=True, text=True, timeout=HANG_S, env=env)
    assert proc.returncode == 0, proc.stderr
    assert "complete: true" in proc.stdout
    d = json.loads(out.read_text())
    assert d["complete"] is True and d["index_sum"] == d["boundary_winding"] == -2
    assert sorted(cp["type"] for cp in d["critical_points"]) == ["minimum"] + ["saddle"] * 3
    assert all(cp["certified"] and cp["revalidated"] for cp in d["critical_points"])
    assert any("scale-free polynomial map" in n for n in d["notes"])
    # Every ETA printed is a number of seconds within a day, or "unknown".
    etas = re.findall(r"ETA (\S+)", proc.stderr)
    assert all(e == "unknown" or float(e) <= 86_400 for e in etas), etas
