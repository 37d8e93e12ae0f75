"""Consistent command-line manners: ``-s`` everywhere, one default
profile, typo suggestions from the command's own options, the reason for exit 3, and a start-up
that does not pay for the heavy libraries."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import typer

from apfcheck.cli import DEFAULT_PROFILE, app, run

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 3600

ROOT = Path(__file__).resolve().parents[2]
PRESET_FILE = ROOT / "apfcheck" / "scenario" / "presets" / "paper.toml"
#: What `apfcheck --help` and `apfcheck scenario check` must not import.
HEAVY = ("sympy", "numba", "codac", "scipy", "casadi", "cvxpy", "clarabel", "matplotlib",
         "hypothesis")


def commands(group=None, path=()):
    group = group or typer.main.get_command(app)
    for name, command in getattr(group, "commands", {}).items():
        yield (*path, name), command
        yield from commands(command, (*path, name))


def options(command) -> dict[str, list[str]]:
    return {p.name: [*p.opts, *p.secondary_opts] for p in command.params}


def test_every_scenario_option_has_the_short_form_s():
    found = [path for path, command in commands() if "scenario" in options(command)
             and "--scenario" in options(command)["scenario"]]
    assert {("verify",), ("equilibria",), ("simulate",), ("falsify",)} <= set(found)
    for path, command in commands():
        opts = options(command).get("scenario", [])
        if "--scenario" in opts:
            assert "-s" in opts, f"apfcheck {' '.join(path)} has --scenario without -s"


def test_every_profile_option_has_the_same_documented_default():
    with_profile = [(path, p) for path, command in commands() for p in command.params
                    if p.name == "profile"]
    assert {path for path, _ in with_profile} >= {("verify",), ("equilibria",)}
    for path, param in with_profile:
        assert param.default == DEFAULT_PROFILE, path
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert f"`{DEFAULT_PROFILE}` (default for every command)" in readme


def usage_error(args, capsys) -> str:
    assert run(args) == 4
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("apfcheck: error: "), err
    return err


def test_typo_suggestions_come_from_the_command_own_options(capsys):
    err = usage_error(["equilibria", "--sc", "paper"], capsys)
    assert "did you mean --scenario?" in err and "--json" not in err
    assert "did you mean --profile?" in usage_error(["verify", "--profil", "ci"], capsys)
    # --steps belongs to simulate, not verify.
    assert "--steps" not in usage_error(["verify", "--stpes", "3"], capsys)
    assert "did you mean --steps or --seed?" in usage_error(["simulate", "--stpes", "3"], capsys)


CRASHES = textwrap.dedent('''\
    from apfcheck.claims import claim


    @claim(id="demo.crash", source="§0", statement="x", scenarios="any")
    def check_crash(ctx):
        raise RuntimeError("bug in the check")
''')


def test_fail_on_refuted_with_only_errors_says_errors_occurred(tmp_path, capsys):
    (tmp_path / "claim_crash.py").write_text(CRASHES)
    args = ["verify", "--claims", str(tmp_path), "-s", "paper", "--out", str(tmp_path / "o"),
            "--format", "json", "--fail-on", "refuted"]
    assert run(args) == 3
    err = capsys.readouterr().err
    assert err.endswith("apfcheck: exit 3: errors occurred (1 ERROR result: the audit itself "
                        "failed there, see the report)\n")


def imported_modules(*args: str) -> set[str]:
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "apfcheck.cli", *args],
                          capture_output=True, text=True, timeout=HANG_S, cwd=ROOT,
                          env={**os.environ, "COLUMNS": "120"})
    assert proc.returncode == 0, proc.stderr[-2000:]
    return {line.rsplit("|", 1)[-1].strip() for line in proc.stderr.splitlines()
            if line.startswith("import time:")}


@pytest.mark.parametrize("args", [["--help"], ["scenario", "check", str(PRESET_FILE)],
                                  ["verify", "--help"]])
def test_start_up_does_not_import_the_heavy_libraries(args):
    modules = imported_modules(*args)
    assert "apfcheck.cli" in modules or "typer" in modules
    heavy = sorted(m for m in modules if m.split(".")[0] in HEAVY)
    assert not heavy, f"apfcheck {' '.join(args)} imported {heavy[:5]}"


def test_control_characters_in_a_scenario_name_do_not_reach_the_terminal(tmp_path, capsys):
    path = tmp_path / "odd.toml"
    path.write_text('name = "bad\\u001b[2Jname\\u0007\\r"\n', encoding="utf-8")
    code = run(["scenario", "check", str(path)])
    captured = capsys.readouterr()
    printed = captured.out + captured.err
    assert "\x1b" not in printed and "\x07" not in printed and "\r" not in printed
    if code == 0:  # (the loader may also refuse such a name: exit 4, one clean line)
        assert captured.out.startswith("ok: bad\\x1b[2Jname\\x07")
    else:
        assert code == 4
