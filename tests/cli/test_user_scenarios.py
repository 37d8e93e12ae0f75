"""A user's own scenario end to end: every claim it meets gets a verdict, every other one says
which need is missing; a file named like a preset is never taken for the preset."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from apfcheck.cli import run
from apfcheck.scenario import dumps_scenario, load_scenario

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 3600

FOREST = Path(__file__).parent / "data" / "forest7.toml"

#: One verify run: simulation, certified equilibria, CBF and pair claims, and one that needs
#: the paper-code preset (so it must be not applicable here).
CLAIM_IDS = ("sim.fires-extinguished", "sim.no-tree-collisions", "thm1.convergence",
             "eq24.equilibrium-solutions", "cbf.forward-invariance", "cbf.liveness",
             "thm2.collision-avoidance", "cbf.sampled-safety", "paper-vs-code")


def test_forest7_is_a_valid_user_scenario():
    s = load_scenario(str(FOREST))
    assert (s.robots.count, len(s.trees), len(s.fires)) == (7, 7, 4)
    assert (s.robots.dynamics, s.sim.filter, s.preset) == ("unicycle", "robotarium", None)


@pytest.fixture(scope="module")
def forest_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("forest") / "out"
    args = ["verify", "--scenario", str(FOREST), "--out", str(out), "--format", "md,json"]
    for claim_id in CLAIM_IDS:
        args += ["--claims-id", claim_id]
    proc = subprocess.run([sys.executable, "-m", "apfcheck.cli", *args], cwd=out.parent,
                          capture_output=True, text=True, timeout=HANG_S,
                          env={**os.environ, "COLUMNS": "120"})
    assert proc.returncode == 0, proc.stderr
    return proc, json.loads((out / "report.json").read_text()), (out / "report.md").read_text()


def test_every_claim_it_meets_gets_a_real_verdict(forest_run):
    _, doc, _ = forest_run
    claims = {c["id"]: c for c in doc["claims"]}
    assert set(claims) == set(CLAIM_IDS)
    ran = {i: c["results"][0]["status"] for i, c in claims.items() if c["results"]}
    assert set(ran) == set(CLAIM_IDS) - {"paper-vs-code"}
    assert "ERROR" not in ran.values()
    assert doc["summary"]["ERROR"] == 0


def test_the_claim_it_does_not_meet_names_the_missing_need(forest_run):
    proc, doc, markdown = forest_run
    (pvc,) = [c for c in doc["claims"] if c["id"] == "paper-vs-code"]
    (na,) = pvc["not_applicable"]
    reason = (f"needs preset:paper-code: the scenario is the file {str(FOREST)!r}, not the "
              "shipped preset 'paper-code'")
    assert na == {"scenario": "forest7", "reason": reason, "missing": ["preset:paper-code"]}
    assert f"n/a paper-vs-code @ forest7: {reason}" in proc.stdout
    assert "n/a (preset:paper-code)" in proc.stdout
    assert f"| n/a: {reason} |" in markdown
    # Claims that ran have no not-applicable record.
    assert all(c["not_applicable"] == [] for c in doc["claims"] if c["id"] != "paper-vs-code")


def test_reproduce_commands_point_at_the_users_file(forest_run):
    _, doc, markdown = forest_run
    assert doc["scenario_info"]["forest7"]["file"] == str(FOREST)
    assert f"apfcheck verify --scenario {FOREST} --claims-id thm1.convergence" in markdown
    assert "--scenario forest7.toml" not in markdown


def test_simulate_without_fires_runs(tmp_path, capsys):
    """No fires: the run ends normally and the fire monitor holds (no max() of nothing)."""
    s = load_scenario("paper")
    path = tmp_path / "nofire.toml"
    path.write_text(dumps_scenario(s).replace('name = "paper"', 'name = "nofire"')
                    .split("[[fires]]")[0] + "[dock]" + dumps_scenario(s).split("[dock]")[1])
    assert load_scenario(str(path)).fires == ()
    out = tmp_path / "run.json"
    assert run(["simulate", "--scenario", str(path), "--steps", "50", "--json", str(out)]) == 0
    assert "fires: none in this scenario" in capsys.readouterr().out
    summary = json.loads(out.read_text())
    assert summary["fires_out_step"] == [] and summary["monitors"]["fires_out"]["holds"]


@pytest.fixture
def named_paper(tmp_path):
    path = tmp_path / "fake.toml"
    path.write_text('name = "paper"\n[robots]\ncount = 1\nbattery = [80]\n')
    return path


def test_a_file_named_paper_beside_the_preset_is_exit_4(named_paper, tmp_path, capsys):
    """Two scenarios called paper do not collide silently."""
    out = tmp_path / "o"
    assert run(["verify", "--scenario", "paper", "--scenario", str(named_paper),
                "--out", str(out)]) == 4
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("apfcheck: error: scenario: two scenarios are named 'paper'")
    assert not out.exists()


def test_a_file_named_paper_is_reported_as_that_file(named_paper, tmp_path, capsys):
    """A file named paper is not the preset: no preset-only claims, and its reproduce commands
    point at the file."""
    out = tmp_path / "o"
    assert run(["verify", "--scenario", str(named_paper), "--out", str(out), "--format",
                "md,json", "--claims-id", "eq19.attractive-gradient",
                "--claims-id", "paper-vs-code"]) == 0
    doc = json.loads((out / "report.json").read_text())
    assert doc["scenario_info"]["paper"]["preset"] is None
    eq19, pvc = doc["claims"]
    assert eq19["results"][0]["status"] == "PROVED"
    assert pvc["results"] == []
    assert pvc["not_applicable"][0]["reason"] == (
        f"needs preset:paper-code: the scenario is the file {str(named_paper)!r}, not the "
        "shipped preset 'paper-code'")
    markdown = (out / "report.md").read_text()
    assert f"apfcheck verify --scenario {named_paper} --claims-id eq19" in markdown
    assert "--scenario paper " not in markdown
    assert f"Scenario file `{named_paper}` (not a shipped preset)." in markdown
