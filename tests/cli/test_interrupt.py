"""Ctrl-C (and SIGTERM) at any moment exits 2 with one line and no traceback, and never leaves
a half-written report; a run stopped mid-way writes the claims that finished, marked
incomplete."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from apfcheck.cli import run

ROOT = Path(__file__).resolve().parents[2]

CLAIMS = textwrap.dedent('''\
    import os
    import time
    from pathlib import Path

    from apfcheck.claims import Verdict, claim


    @claim(id="demo.fast", source="§0", statement="1 + 1 = 2", scenarios="any")
    def check_fast(ctx):
        return Verdict.proved("exact integer arithmetic")


    @claim(id="demo.slow", source="§0", statement="takes its time", scenarios="any",
           timeout_s=600)
    def check_slow(ctx):
        Path(os.environ["APFCHECK_TEST_MARKER"]).write_text("started")
        time.sleep(300)
        return Verdict.proved("never reached")
''')


@pytest.fixture
def claims_dir(write_claims):
    return write_claims(CLAIMS)


def start(*args, env=None):
    return subprocess.Popen([sys.executable, *args], cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True,
                            env={**os.environ, **(env or {})})


def own_lines(stderr: str) -> list[str]:
    """stderr without the ``-X importtime`` lines."""
    return [line for line in stderr.splitlines() if not line.startswith("import time:")]


def interrupt_when_imported(module: str, out: Path) -> tuple[int, list[str]]:
    """Start ``verify`` and send SIGINT as soon as ``module`` has been imported."""
    proc = start("-X", "importtime", "-m", "apfcheck.cli", "verify", "-s", "paper",
                 "--claims-id", "eq7.repulsive-gradient", "--out", str(out))
    seen = []
    for line in proc.stderr:
        seen.append(line)
        name = line.rstrip().split("|")[-1].strip()
        if line.startswith("import time:") and (name == module or name.startswith(f"{module}.")):
            proc.send_signal(signal.SIGINT)
            break
    else:
        pytest.fail(f"{module} was never imported:\n{''.join(seen[-5:])}")
    # Read on through the same buffered pipe (communicate() would skip what it holds).
    err = "".join(seen) + proc.stderr.read()
    return proc.wait(timeout=300), own_lines(err)


@pytest.mark.parametrize("module", ["typer", "apfcheck.errors", "sympy", "scipy"])
def test_ctrl_c_while_modules_import_is_exit_2_with_one_line(module, tmp_path):
    code, lines = interrupt_when_imported(module, tmp_path / "out")
    assert code == 2, lines
    assert lines == ["apfcheck: interrupted"]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_run_stopped_mid_way_writes_the_finished_claims_marked_incomplete(
        sig, claims_dir, tmp_path):
    out, marker = tmp_path / "out", tmp_path / "marker"
    out.mkdir()
    (out / "report.json").write_text("an older report\n")
    proc = start("-m", "apfcheck.cli", "verify", "--claims", str(claims_dir), "-s", "paper",
                 "--out", str(out), "--format", "json,md",
                 env={"APFCHECK_TEST_MARKER": str(marker)})
    deadline = time.monotonic() + 300
    while not marker.exists():
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() < deadline, "the slow claim never started"
        time.sleep(0.05)
    proc.send_signal(sig)
    err = proc.stderr.read()
    proc.wait(timeout=120)
    assert proc.returncode == 2, err
    assert err == (f"apfcheck: interrupted; the finished results are in {str(out)!r}, "
                   "marked incomplete\n")
    doc = json.loads((out / "report.json").read_text())
    assert doc["complete"] is False
    assert doc["incomplete_reason"] == "interrupted after 1 of 2 claim runs"
    assert [c["id"] for c in doc["claims"] if c["results"]] == ["demo.fast"]
    md = (out / "report.md").read_text()
    assert "**Incomplete run:** interrupted after 1 of 2 claim runs." in md
    assert sorted(p.name for p in out.iterdir()) == [
        ".apfcheck-manifest.json", "report.json", "report.md"]


def test_an_internal_error_mid_run_writes_the_finished_claims_and_exits_3(
        claims_dir, tmp_path, capsys, monkeypatch):
    import apfcheck.claims.runner as runner

    real, calls = runner._run_one, []

    def breaks_second(*args, **kwargs):
        calls.append(args)
        if len(calls) == 2:
            raise MemoryError("out of memory between claims")
        return real(*args, **kwargs)

    monkeypatch.setattr(runner, "_run_one", breaks_second)
    (claims_dir / "claim_demo.py").write_text(CLAIMS.replace("time.sleep(300)", "pass"))
    out = tmp_path / "out"
    assert run(["verify", "--claims", str(claims_dir), "-s", "paper", "--out", str(out),
                "--format", "json"]) == 3
    err = capsys.readouterr().err
    assert err == ("apfcheck: internal error: MemoryError: out of memory between claims; the "
                   f"finished results are in {str(out)!r}, marked incomplete\n")
    doc = json.loads((out / "report.json").read_text())
    assert (doc["complete"], doc["summary"]["PROVED"]) == (False, 1)
    assert doc["incomplete_reason"] == ("MemoryError: out of memory between claims after 1 of "
                                        "2 claim runs")


def test_ctrl_c_that_an_extension_turns_into_an_import_error_is_still_exit_2(
        tmp_path, capsys, monkeypatch):
    # codac's module initialisation, interrupted, raises "ImportError: initialization failed".
    def import_codac(*args, **kwargs):
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt:
            raise ImportError("initialization failed") from None

    monkeypatch.setattr("apfcheck.claims.collect_claims", import_codac)
    assert run(["verify", "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err == "apfcheck: interrupted\n"
    assert not (tmp_path / "out").exists()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
