"""Two ``apfcheck verify`` runs with the same seed write byte-identical report sets; only
``--timings`` adds wall-clock data, and all of it sits in ``started_at`` and the per-result
``timings`` blocks; and a machine kept busy by other processes gives the same bytes."""

import contextlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 3600

ROOT = Path(__file__).resolve().parents[2]
#: One cheap symbolic claim, and one whose evidence measures certification times.
CLAIMS = ("eq7.repulsive-gradient", "eq24.equilibrium-solutions")


def verify(out: Path, *extra: str) -> None:
    args = [sys.executable, "-m", "apfcheck.cli", "verify", "-s", "paper", "--out", str(out)]
    for claim_id in CLAIMS:
        args += ["--claims-id", claim_id]
    proc = subprocess.run([*args, *extra], cwd=ROOT, capture_output=True, text=True,
                          timeout=HANG_S)
    assert proc.returncode == 0, proc.stderr


def files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("reproducible")
    for name in ("a", "b"):
        verify(base / name)
    verify(base / "timed", "--timings")
    return base


def test_two_runs_write_the_same_bytes(runs):
    a, b = files(runs / "a"), files(runs / "b")
    assert sorted(a) == sorted(b)
    assert {"report.md", "report.html", "report.json", ".apfcheck-manifest.json"} <= set(a)
    assert any(name.startswith("figures/") for name in a)
    differing = [name for name in a if a[name] != b[name]]
    assert not differing, f"these files differ between two runs: {differing}"


def test_without_timings_no_wall_clock_data_is_written(runs):
    doc = json.loads((runs / "a" / "report.json").read_text())
    assert doc["started_at"] is None
    results = [r for c in doc["claims"] for r in c["results"]]
    assert results and not any("timings" in r for r in results)
    assert "Duration:" not in (runs / "a" / "report.md").read_text()


def test_timings_holds_every_measured_time(runs):
    timed = json.loads((runs / "timed" / "report.json").read_text())
    plain = json.loads((runs / "a" / "report.json").read_text())
    assert timed["started_at"].endswith("+00:00")
    for claim in timed["claims"]:
        for result in claim["results"]:
            assert result["timings"]["total_s"] > 0
    # The certification times left the evidence for the timings block...
    eq24 = next(c for c in timed["claims"] if c["id"] == "eq24.equilibrium-solutions")
    keys = set(eq24["results"][0]["timings"])
    assert any(k.endswith("certification_stats.seconds") for k in keys), keys
    # ...and apart from started_at and timings, a timed run equals an untimed one.
    timed["started_at"] = None
    for claim in timed["claims"]:
        for result in claim["results"]:
            del result["timings"]
    assert timed == plain


@contextlib.contextmanager
def busy_loops(count: int = 2):
    """``count`` processes that each keep one core busy, pinned beside the audit."""
    cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
             for _ in range(count)]
    for i, proc in enumerate(procs):
        if cores:
            os.sched_setaffinity(proc.pid, {cores[i % len(cores)]})
    try:
        yield procs
    finally:
        for proc in procs:
            proc.kill()
            proc.wait()


@pytest.mark.xdist_group("quick-audit")
def test_a_loaded_machine_gives_the_same_report(fresh_quick_audit, readme_verify, tmp_path):
    # The README's whole quick audit (both presets, sensitivity pass included): the session's
    # run of it (tests/conftest.py), and the same command again with two busy loops pinned on
    # the cores beside it.  Every budget is counted in work, so the verdicts, their evidence
    # and the robustness labels do not move.  (Reusing the session's run saves a whole audit.)
    loaded = tmp_path / "loaded"
    with busy_loops(2) as loops:
        proc = subprocess.run(readme_verify(loaded), cwd=ROOT, capture_output=True, text=True,
                              timeout=HANG_S)
        assert all(p.poll() is None for p in loops)  # the load was there the whole time
    assert proc.returncode == 0, proc.stderr
    idle = (fresh_quick_audit / "report.json").read_bytes()
    assert json.loads(idle)["complete"] is True
    assert idle == (loaded / "report.json").read_bytes()
