"""benchmarks/fuzz_scenarios.py keeps its contract: JSON last line, --check fails on a miss.

Run as a subprocess: the script lowers RLIMIT_AS for its own process.
"""

import json
import subprocess
import sys
from pathlib import Path

from apfcheck.scenario.mutations import KINDS

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 3600

SCRIPT = Path(__file__).resolve().parents[3] / "benchmarks" / "fuzz_scenarios.py"
KEYS = {"files", "uncaught", "over_time", "peak_rss_mb", "unnamed_key_messages"}


def fuzz(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True,
                          timeout=HANG_S)


def test_one_file_per_class_meets_the_targets_and_ends_with_json():
    n = len(KINDS)
    proc = fuzz("--files", str(n), "--check")
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert KEYS <= set(result) and result["files"] == n
    assert result["uncaught"] == result["over_time"] == result["unnamed_key_messages"] == 0
    assert len(result["per_class"]) == n  # files cycle through every mutation class


def test_check_mode_exits_non_zero_when_a_target_is_missed():
    # A limit no file can meet: every one is over time, and --check must say so.
    proc = fuzz("--files", "3", "--check", "--time-limit", "1e-6", "--clock", "cpu")
    assert proc.stdout.strip(), proc.stderr[-2000:]  # an alarm that escaped ends it early
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["over_time"] >= 1 and not result["targets_met"]
    assert proc.returncode == 1
    assert "target missed" in proc.stdout
