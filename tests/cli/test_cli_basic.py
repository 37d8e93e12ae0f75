"""The apfcheck command line end to end: help, exit codes, one-line errors, written reports."""

import json
import os
import subprocess
import sys

import pytest

import apfcheck
from apfcheck.cli import run
from apfcheck.scenario import load_scenario, loads_scenario

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 3600

CLAIMS = '''\
from apfcheck.claims import RecheckResult, Verdict, Witness, claim


@claim(id="demo.identity", source="§0 eq. 1", statement="1 + 1 = 2", scenarios="any")
def check_identity(ctx):
    return Verdict.proved(f"exact integer arithmetic on {ctx.scenario.name}")


@claim(id="demo.code-only", source="§0 eq. 2", statement="code repels fires",
       needs=("preset:paper-code",))
def check_code(ctx):
    return Verdict.not_refuted("nothing found", budget={"samples": ctx.settings.search_samples})
'''

REFUTED = '''\
from apfcheck.claims import RecheckResult, Verdict, Witness, claim


def recheck(w):
    return RecheckResult(True, "integer arithmetic", "2 != 3")


@claim(id="demo.false", source="§0", statement="1 + 1 = 3", scenarios="any")
def check_false(ctx):
    return Verdict.refuted(
        "1 + 1 is 2", Witness("expression", {"lhs": "1 + 1", "rhs": "3", "difference": "-1"},
                              recheck=recheck))
'''

CODE_ONLY = '''\
from apfcheck.claims import Verdict, claim


@claim(id="demo.code-only", source="§0", statement="x", needs=("preset:paper-code",))
def check_code(ctx):
    return Verdict.proved("ok")
'''

CRASHES = '''\
from apfcheck.claims import claim


@claim(id="demo.crash", source="§0", statement="x", scenarios="any")
def check_crash(ctx):
    raise RuntimeError("bug in the check")
'''


def cli(*args, cwd, env=None):
    """Run ``python -m apfcheck.cli`` in a subprocess."""
    return subprocess.run(
        [sys.executable, "-m", "apfcheck.cli", *args],
        cwd=cwd, capture_output=True, text=True, timeout=HANG_S,
        env={**os.environ, "COLUMNS": "120", **(env or {})},
    )


def one_error_line(stderr):
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("apfcheck: error: ")
    assert "Traceback" not in stderr
    return lines[0]


@pytest.fixture
def claims_dir(write_claims):
    return write_claims(CLAIMS, "my_claims")


@pytest.mark.parametrize(
    "command", [[], ["verify"], ["scenario"], ["scenario", "show"], ["scenario", "check"]]
)
def test_help_on_every_command(command, tmp_path):
    proc = cli(*command, "--help", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Usage: apfcheck" in proc.stdout
    assert proc.stderr == ""


def test_version(tmp_path):
    proc = cli("--version", cwd=tmp_path)
    assert (proc.returncode, proc.stdout.strip()) == (0, f"apfcheck {apfcheck.__version__}")


def test_unknown_option_is_exit_4_with_one_line(tmp_path):
    proc = cli("verify", "--no-such-option", cwd=tmp_path)
    assert proc.returncode == 4
    assert "--no-such-option" in one_error_line(proc.stderr)
    assert proc.stdout == ""


def test_verify_writes_reports(claims_dir, tmp_path):
    out = tmp_path / "out"
    proc = cli("verify", "--claims", str(claims_dir), "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "report.json").read_text())
    assert doc["scenarios"] == ["paper", "paper-code"]
    assert [c["id"] for c in doc["claims"]] == ["demo.identity", "demo.code-only"]
    assert [r["status"] for r in doc["claims"][0]["results"]] == ["PROVED", "PROVED"]
    assert doc["claims"][1]["results"][0]["evidence"]["search_budget"] == {"samples": 2000}
    markdown = (out / "report.md").read_text()
    assert ("| [demo.identity](#demo.identity) | §0 eq. 1 | **PROVED** · *robust* | "
            "**PROVED** · *robust* |") in markdown
    assert (out / "figures").is_dir()
    # The console summary lists each claim and where the reports went.
    assert "demo.identity" in proc.stdout and "NOT_REFUTED" in proc.stdout
    assert str(out / "report.md") in proc.stdout


def test_bad_scenario_file_exits_4_and_writes_nothing(claims_dir, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "mine"\nsurprise = 1\n')
    out = tmp_path / "out"
    proc = cli("verify", "--scenario", str(bad), "--claims", str(claims_dir), "--out", str(out),
               cwd=tmp_path)
    assert proc.returncode == 4
    assert "surprise" in one_error_line(proc.stderr)
    assert not out.exists()


def test_scenario_show_loads_back_and_check_accepts_it(tmp_path):
    proc = cli("scenario", "show", "paper", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert loads_scenario(proc.stdout) == load_scenario("paper")
    path = tmp_path / "paper.toml"
    path.write_text(proc.stdout)
    check = cli("scenario", "check", str(path), cwd=tmp_path)
    assert (check.returncode, check.stdout) == (0, "ok: paper (5 robots, 2 trees, 3 fires)\n")


# The remaining tests call the same entry point in-process, which is much faster.


def test_scenario_check_invalid_file(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text('name = "x"\n[robots]\ncount = -1\n')
    assert run(["scenario", "check", str(path)]) == 4
    assert "robots.count" in one_error_line(capsys.readouterr().err)


def test_every_option_is_validated_before_running(claims_dir, tmp_path, capsys, monkeypatch):
    def must_not_run(*args, **kwargs):
        raise AssertionError("claims ran despite bad input")

    monkeypatch.setattr("apfcheck.claims.run_claims", must_not_run)
    out = tmp_path / "out"
    base = ["verify", "--claims", str(claims_dir), "--out", str(out)]
    cases = {
        ("--profile", "fast"): "profile must be one of quick, ci, deep",
        ("--fail-on", "sometimes"): "fail-on: expected one of",
        ("--format", "md,pdf"): "format: expected one of",
        ("--seed", "-3"): "seed must be a non-negative int",
        ("--scenario", "no-such-preset"): "no such preset or file",
        ("--scenario", "paper", "--scenario", str(tmp_path / "missing.toml")): "missing.toml",
        ("--claims", str(tmp_path / "nowhere")): "no such file or directory",
    }
    for extra, expected in cases.items():
        assert run([*base, *extra]) == 4, extra
        assert expected in one_error_line(capsys.readouterr().err)
    assert not out.exists()


def test_unknown_format_is_refused(claims_dir, tmp_path, capsys):
    assert run(["verify", "--claims", str(claims_dir), "--format", "pdf",
                "--out", str(tmp_path / "o")]) == 4
    line = one_error_line(capsys.readouterr().err)
    assert "format" in line and "pdf" in line
    assert not (tmp_path / "o").exists()


def test_out_that_is_a_file_is_refused(claims_dir, tmp_path, capsys):
    taken = tmp_path / "taken"
    taken.write_text("")
    assert run(["verify", "--claims", str(claims_dir), "--out", str(taken)]) == 4
    assert "out: not a directory" in one_error_line(capsys.readouterr().err)


def test_claim_file_that_fails_to_import_is_exit_4(tmp_path, capsys):
    (tmp_path / "claim_broken.py").write_text("import not_a_module_anywhere\n")
    assert run(["verify", "--claims", str(tmp_path), "--out", str(tmp_path / "o")]) == 4
    assert "claim_broken.py: import failed" in one_error_line(capsys.readouterr().err)
    assert not (tmp_path / "o").exists()


def test_fail_on_selects_the_exit_code(tmp_path, capsys):
    (tmp_path / "claim_refuted.py").write_text(REFUTED)
    args = ["verify", "--claims", str(tmp_path), "--scenario", "paper", "--out",
            str(tmp_path / "o")]
    assert run(args) == 0  # default --fail-on never: the audit ran, whatever it found
    assert run([*args, "--fail-on", "refuted"]) == 1
    assert run([*args, "--fail-on", "inconclusive"]) == 1
    capsys.readouterr()


def test_crashing_claim_is_error_and_exit_3_under_fail_on(tmp_path, capsys):
    (tmp_path / "claim_crash.py").write_text(CRASHES)
    out = tmp_path / "o"
    args = ["verify", "--claims", str(tmp_path), "--scenario", "paper", "--out", str(out)]
    assert run([*args, "--fail-on", "refuted"]) == 3
    doc = json.loads((out / "report.json").read_text())
    result = doc["claims"][0]["results"][0]
    assert (result["status"], result["message"]) == ("ERROR", "RuntimeError: bug in the check")


def test_claims_id_filters_by_exact_id_or_glob(claims_dir, tmp_path, capsys):
    out = tmp_path / "o"
    base = ["verify", "--claims", str(claims_dir), "--out", str(out)]
    assert run([*base, "--claims-id", "demo.code-*"]) == 0
    doc = json.loads((out / "report.json").read_text())
    assert [c["id"] for c in doc["claims"]] == ["demo.code-only"]
    assert run([*base, "--claims-id", "nothing.matches"]) == 5
    err = capsys.readouterr().err
    assert "'nothing.matches' matches no collected claim" in err
    assert "no claims collected" in err


def test_no_applicable_claim_is_exit_5(tmp_path, capsys):
    (tmp_path / "claim_code.py").write_text(CODE_ONLY)
    out = tmp_path / "o"
    assert run(["verify", "--claims", str(tmp_path), "--scenario", "paper", "--out", str(out)]) == 5
    assert "none of the 1 selected applies" in capsys.readouterr().err
    assert not out.exists()


def test_unexpected_exception_is_internal_error_3(claims_dir, tmp_path, capsys, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("renderer bug")

    monkeypatch.setattr("apfcheck.report.write_reports", broken)
    args = ["verify", "--claims", str(claims_dir), "--out", str(tmp_path / "o")]
    assert run(args) == 3
    err = capsys.readouterr().err
    assert err == "apfcheck: internal error: RuntimeError: renderer bug\n"
    monkeypatch.setenv("APFCHECK_DEBUG", "1")
    assert run(args) == 3
    err = capsys.readouterr().err
    assert "Traceback" in err and err.endswith("apfcheck: internal error: RuntimeError: "
                                               "renderer bug\n")


def test_keyboard_interrupt_is_exit_2(claims_dir, tmp_path, capsys, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("apfcheck.claims.run_claims", interrupted)
    assert run(["verify", "--claims", str(claims_dir), "--out", str(tmp_path / "o")]) == 2


def test_scenario_show_census_lists_every_key_with_what_fixes_it(capsys):
    assert run(["scenario", "show", "paper", "--census"]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line for line in out.splitlines()[2:] if line and " " in line}
    assert "text, fixed[" in rows["potential.k_att"] and "§1.5" in rows["potential.k_att"]
    assert "assumption idle-rule" in rows["sim.idle"] and "[avoid]" in rows["sim.idle"]
    assert out.rstrip().endswith("0 uncovered.")


def test_scenario_show_variant_writes_a_scenario_that_declares_the_departure(capsys, tmp_path):
    assert run(["scenario", "show", "paper", "--variant", "surface"]) == 0
    s = loads_scenario(capsys.readouterr().out)
    assert (s.name, s.potential.distance) == ("paper+surface", "surface")
    assert run(["scenario", "show", "paper", "--variant", "nope"]) == 4
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "--variant" in line and "nope" in line and "surface" in line
    assert run(["scenario", "show", "paper", "--census", "--annotated"]) == 4
