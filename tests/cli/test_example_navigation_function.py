"""The examples/navigation-function audit runs end to end with the verdicts its README states."""

import json
import subprocess
import sys
from pathlib import Path

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 3600

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "navigation-function"


def test_navigation_function_example_audit(tmp_path):
    out = tmp_path / "report"
    cmd = [sys.executable, "-m", "apfcheck.cli", "verify",
           "--scenario", str(EXAMPLE / "scenario.toml"),
           "--claims", str(EXAMPLE / "proofs"),
           "--claims", str(ROOT / "proofs" / "claim_goal_minimum.py"),
           "--claims", str(ROOT / "proofs" / "claim_lyapunov.py"),
           "--claims", str(ROOT / "proofs" / "claim_s3_simulation.py"),
           "--profile", "quick", "--fail-on", "never", "--format", "json", "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1500, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    report = json.loads((out / "report.json").read_text())
    status = {c["id"]: c["results"][0]["status"] for c in report["claims"] if c["results"]}
    # What the navigation function promises, certified.
    assert status["nf.unique-minimum"] == "PROVED"
    assert status["potential.goal-minimum"] == "PROVED"
    assert status["lyapunov.decrease"] == "PROVED"
    # The simulator ran this very potential; no simulation claim may crash.
    sim = {k: v for k, v in status.items() if k.startswith("sim.")}
    assert sim and "ERROR" not in sim.values()
    assert "ERROR" not in status.values()


def test_init_scaffolds_a_project_that_checks(tmp_path):
    target = tmp_path / "audit"
    proc = subprocess.run([sys.executable, "-m", "apfcheck.cli", "init", str(target)],
                          capture_output=True, text=True, timeout=HANG_S)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in target.rglob("*") if p.is_file()) == [
        "README.md", "claim_mine.py", "scenario.toml"]
    check = subprocess.run([sys.executable, "-m", "apfcheck.cli", "scenario", "check",
                            str(target / "scenario.toml")], capture_output=True, text=True,
                           timeout=HANG_S)
    assert check.returncode == 0, check.stderr
    again = subprocess.run([sys.executable, "-m", "apfcheck.cli", "init", str(target)],
                           capture_output=True, text=True, timeout=HANG_S)
    assert again.returncode == 4
    assert again.stderr.strip().count("\n") == 0 and "not an empty folder" in again.stderr
