"""End-to-end: ``apfcheck monitor`` scores a recorded trajectory (docs/monitor.md)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from apfcheck.cli import run

ROOT = Path(__file__).resolve().parents[2]
TRACE = ROOT / "tests" / "data" / "script_trace.npz"
SCHEMA = ROOT / "docs" / "schemas" / "monitor.schema.json"


def test_monitor_on_the_script_trace_gives_the_scripts_events(tmp_path, capsys):
    out = tmp_path / "m.json"
    assert run(["monitor", "--scenario", "paper-code", "--trace", str(TRACE),
                "--json", str(out)]) == 0
    text = capsys.readouterr().out
    doc = json.loads(out.read_text(encoding="utf-8"))
    events = [(e["iteration"], e["kind"], e["fire"] if e["kind"] == "fire_out"
               else e["robots"][0]) for e in doc["events"]]
    assert events == [(641, "fire_out", 0), (1200, "low_battery", 3), (1425, "recharge", 3),
                      (1605, "fire_out", 1), (2274, "fire_out", 2)]
    assert all(e["step"] == e["iteration"] + 1 for e in doc["events"])
    assert doc["fires_out_step"] == [642, 1606, 2275]
    assert doc["rules"] == {"sim.allocation": "fixed-order", "fire.burn": "current",
                            "fire.pause_when_any_low": True, "sim.zone_test": "pre-step",
                            "energy.recharge_order": "after-fires"}
    assert doc["steps"] == 2275 and doc["robots"] == 5
    assert all(m["holds"] for m in doc["monitors"].values())
    assert "step 642 (iteration 641): fire 1 out" in text
    assert "step 1201 (iteration 1200): robot 4 battery below the low threshold" in text
    assert "robotarium_errors" in text


def test_monitor_json_matches_its_schema(tmp_path, capsys):
    jsonschema = pytest.importorskip("jsonschema", reason="install the [test] extra")
    out = tmp_path / "m.json"
    assert run(["monitor", "-s", "paper-code", "-t", str(TRACE), "--json", str(out)]) == 0
    capsys.readouterr()
    schema = json.loads(SCHEMA.read_text(encoding="utf-8"))
    validator = jsonschema.Draft202012Validator(schema)
    doc = json.loads(out.read_text(encoding="utf-8"))
    validator.validate(doc)
    broken = dict(doc)
    del broken["rules"]
    assert not validator.is_valid(broken)


def test_monitor_scores_a_csv_log_of_a_single_integrator_team(tmp_path, capsys):
    f = tmp_path / "run.csv"
    # Robot 1 sits in fire 1's zone (paper's fires) for 30 steps; the others stand still.
    rows = ["step,robot,x,y"]
    for k in range(31):
        for i, (x, y) in enumerate([(-0.8, 0.5), (-0.3, -0.8), (0.0, -0.8), (0.3, -0.8),
                                    (0.6, -0.8)]):
            rows.append(f"{k},{i},{x},{y}")
    f.write_text("\n".join(rows) + "\n", encoding="utf-8")
    out = tmp_path / "m.json"
    assert run(["monitor", "-s", "paper", "--trace", str(f), "--json", str(out)]) == 0
    doc = json.loads(out.read_text(encoding="utf-8"))
    assert doc["steps"] == 30
    assert doc["final_fire_intensity"][0] == pytest.approx(1.0 - 30 * 0.001)
    assert doc["monitors"]["fires_out"]["holds"] is False
    assert "VIOLATED" in capsys.readouterr().out


@pytest.mark.parametrize(("args", "words"), [
    (["--trace", "missing.npz"], "trace: no such file"),
    (["--trace", "x.txt"], "trace: expected a .csv, .npz, .parquet, .pq file"),
    (["--trace", str(TRACE), "--startup-steps", "-1"], "--startup-steps: expected an integer"),
    (["--trace", str(TRACE), "--startup-steps", "5000"], "trace startup_steps: expected fewer"),
])
def test_bad_input_exits_4_with_one_line_and_writes_nothing(tmp_path, capsys, args, words):
    out = tmp_path / "m.json"
    assert run(["monitor", "-s", "paper-code", *args, "--json", str(out)]) == 4
    err = capsys.readouterr().err.strip()
    assert words in err, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()


def test_a_trace_for_another_team_exits_4_naming_the_field(tmp_path, capsys):
    f = tmp_path / "three.npz"
    np.savez(f, poses=np.zeros((4, 3, 3)))
    assert run(["monitor", "-s", "paper-code", "--trace", str(f)]) == 4
    err = capsys.readouterr().err
    assert "trace poses: 3 robots per state, but the scenario has robots.count = 5" in err
