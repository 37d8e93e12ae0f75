"""The ``apfcheck`` command line: parse, call the library, render, map to an exit code.

This module stays thin.  It validates every option and loads every scenario before any claim
runs, so bad input exits 4 with one line and writes nothing.  It must not compute verdicts or
format reports itself; ``apfcheck.claims`` and ``apfcheck.report`` do.

Exit codes (README, "Command line"): 0 ok, 1 REFUTED under ``--fail-on refuted``, 2 interrupted,
3 internal error, 4 usage or invalid input, 5 no claims, 6 INCONCLUSIVE under
``--fail-on inconclusive``.
"""

from __future__ import annotations

import contextlib
import difflib
import errno
import fnmatch
import os
import signal
import sys
import threading
import traceback
from pathlib import Path
from typing import Annotated


def _interrupted_while_loading(signum: int, frame: object) -> None:
    # Ctrl-C while this module loads: nothing has been written, and a KeyboardInterrupt
    # here would surface as a traceback from the import machinery; leave at once instead.
    sys.stderr.write("apfcheck: interrupted\n")
    sys.stderr.flush()
    os._exit(2)


_IN_MAIN_THREAD = threading.current_thread() is threading.main_thread()
_LOADING_SIGINT = signal.signal(signal.SIGINT, _interrupted_while_loading) if _IN_MAIN_THREAD \
    else None

try:
    # Only light modules here: SymPy, numba, codac and the solvers load inside the commands,
    # under run()'s Ctrl-C handling, and `apfcheck --help` never pays for them.
    import typer

    import apfcheck
    from apfcheck.errors import (
        ClaimCollectionError,
        ExitCode,
        InvalidArgument,
        InvalidScenario,
        InvalidTrace,
        OutputError,
        SafetyTimeLimit,
    )
    from apfcheck.fileio import STORAGE_ERRNOS
except KeyboardInterrupt:  # Ctrl-C while the command line itself loads: nothing written yet
    print("apfcheck: interrupted", file=sys.stderr)
    raise SystemExit(2) from None  # ExitCode.INTERRUPTED; the import may be what was stopped

__all__ = ["app", "main", "run"]

#: Typer turns a KeyboardInterrupt into exit code 130; apfcheck documents 2.
_TYPER_INTERRUPT = 130

#: Errors that mean the user's input (or machine: a full disk) is wrong, not that apfcheck is.
_INPUT_ERRORS = (InvalidScenario, InvalidArgument, InvalidTrace, ClaimCollectionError,
                 OutputError)

#: errno values of an ``OSError`` that means the disk is full, whichever command hit it.
_FULL_DISK = {e: STORAGE_ERRNOS[e] for e in (errno.ENOSPC, errno.EDQUOT)}

#: The profile every command uses unless ``--profile`` says otherwise.
DEFAULT_PROFILE = "quick"

_STATUS_STYLE = {
    "PROVED": "green",
    "REFUTED": "bold red",
    "NOT_REFUTED": "cyan",
    "INCONCLUSIVE": "yellow",
    "ERROR": "bold magenta",
}

app = typer.Typer(
    name="apfcheck",
    help="Audit artificial-potential-field multi-robot controllers against the claims made "
    "about them.",
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
    epilog="Environment: APFCHECK_DEBUG=1 prints the traceback of an internal error (exit 3). "
    "Progress goes to stderr: a bar on a terminal, else a line every "
    "APFCHECK_PROGRESS_INTERVAL seconds (default 10); APFCHECK_PROGRESS=0 turns it off. "
    "Kernels compiled for a scenario's own potential are cached in APFCHECK_CACHE_DIR "
    "(default $XDG_CACHE_HOME/apfcheck or ~/.cache/apfcheck; empty: no cache). "
    "Scenario keys: docs/scenario.md.",
)
scenario_app = typer.Typer(
    help="Show a preset scenario or check a scenario file.",
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)
app.add_typer(scenario_app, name="scenario")

#: Subsystems that add commands of their own (``equilibria``, ``simulate``, ``falsify``, ...).
#: Each module defines ``register(app)``; keeping them apart keeps this module thin.
COMMAND_MODULES = (
    "apfcheck.equilibria.commands",
    "apfcheck.sim.commands",
    "apfcheck.falsify.commands",
    "apfcheck.sweep.commands",
    "apfcheck.init.commands",
)


def _register_command_modules() -> None:
    import importlib

    for name in COMMAND_MODULES:  # every one ships with the package: a missing one is a bug
        importlib.import_module(name).register(app)


def _show_version(value: bool) -> None:
    if value:
        typer.echo(f"apfcheck {apfcheck.__version__}")
        raise typer.Exit(0)


@app.callback(invoke_without_command=True)
def _root(
    ctx: typer.Context,
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_show_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    """Audit artificial-potential-field multi-robot controllers against the claims made
    about them."""
    if ctx.invoked_subcommand is None:
        typer.echo(ctx.get_help())
        raise typer.Exit(0)


@scenario_app.callback(invoke_without_command=True)
def _scenario_root(ctx: typer.Context) -> None:
    """Show a preset scenario or check a scenario file."""
    if ctx.invoked_subcommand is None:
        typer.echo(ctx.get_help())
        raise typer.Exit(0)


def _verify_settings(profile: str, *, seed: int | None, workers: int | None, force: bool,
                     scheduler: str | None, sensitivity_runs: int | None, fail_on: str):
    """The profile with ``verify``'s overrides, each option checked first."""
    from apfcheck.claims.runner import FAIL_ON
    from apfcheck.settings import get_profile

    settings = get_profile(profile)
    if seed is not None:
        settings = settings.replace(seed=seed)
    if workers is not None:
        if workers < 1:
            raise InvalidArgument(f"--workers must be at least 1, got --workers {workers}")
        from apfcheck.sweep.commands import check_workers

        check_workers(workers, force=force)  # N processes: at most the cores unless --force
    if scheduler is not None and not scheduler.strip():
        raise InvalidArgument(f"--scheduler must be an address, got --scheduler {scheduler!r}")
    if sensitivity_runs is not None:
        if sensitivity_runs < 0:
            raise InvalidArgument(f"sensitivity-runs: expected an integer >= 0, got "
                                  f"{sensitivity_runs}")
        settings = settings.replace(sensitivity_runs=sensitivity_runs)
    if fail_on not in FAIL_ON:
        raise InvalidArgument(f"fail-on: expected one of {', '.join(FAIL_ON)}, got {fail_on!r}")
    return settings


def _selected_claims(claims: list[Path] | None, claims_glob: str, builtin: bool | None,
                     claims_id: list[str] | None) -> list:
    """The collected claims ``verify`` runs, narrowed by ``--claims-id`` (with a warning for
    a pattern that matches none)."""
    from apfcheck.claims import collect_claims

    include_builtin = builtin if builtin is not None else not claims
    collected = collect_claims(claims or None, glob=claims_glob, include_builtin=include_builtin)
    if claims_id:
        for pattern in claims_id:
            if not any(fnmatch.fnmatchcase(c.spec.id, pattern) for c in collected):
                _say(f"warning: --claims-id {pattern!r} matches no collected claim")
        collected = [
            c for c in collected if any(fnmatch.fnmatchcase(c.spec.id, p) for p in claims_id)
        ]
    return collected


#: ``verify`` options declared apart, so its signature stays readable.
_TimingsOption = Annotated[
    bool,
    typer.Option(
        "--timings",
        help="Record the start time and how long each claim took. Without it the reports "
        "hold no wall-clock data and two runs with the same seed are byte-identical.",
    ),
]

_SensitivityRunsOption = Annotated[
    int | None,
    typer.Option("--sensitivity-runs", metavar="N",
                 help="Override the profile's budget of re-runs under other assumption "
                 "readings (0 turns the sensitivity pass off)."),
]

_WorkersOption = Annotated[
    int | None,
    typer.Option("--workers", metavar="N",
                 help="Worker processes for the claim runs and the sensitivity re-runs "
                 "(default: the number of cores; 1 runs everything in this process). "
                 "The report is the same for any N."),
]

_SchedulerOption = Annotated[
    str | None,
    typer.Option("--scheduler", metavar="ADDRESS",
                 help="Run the claim runs and re-runs on the Dask cluster at ADDRESS "
                 "(e.g. tcp://10.0.0.5:8786); its workers need apfcheck installed."),
]

_WhereOption = Annotated[
    list[Path] | None,
    typer.Option("--where", metavar="DIR",
                 help="Add a \"where it holds\" section to report.md/.html from the sweep "
                 "(sweep.json) and pavings (apfcheck region *.json) in DIR; repeat."),
]


@app.command()
def verify(
    scenario: Annotated[
        list[str] | None,
        typer.Option(
            "--scenario", "-s", metavar="NAME|FILE",
            help="Preset name or scenario TOML file; repeat for several. Default: all presets.",
        ),
    ] = None,
    claims: Annotated[
        list[Path] | None,
        typer.Option(
            "--claims", metavar="PATH",
            help="Claim file or folder; repeat for several. Default: the shipped claims "
            "(and ./proofs in a checkout).",
        ),
    ] = None,
    claims_glob: Annotated[
        str, typer.Option("--claims-glob", metavar="GLOB", help="File pattern in claim folders.")
    ] = "claim_*.py",
    claims_id: Annotated[
        list[str] | None,
        typer.Option(
            "--claims-id", metavar="ID",
            help="Run only claims with this id (glob patterns allowed); repeat for several.",
        ),
    ] = None,
    builtin: Annotated[
        bool | None,
        typer.Option(
            "--builtin/--no-builtin",
            help="Also run the shipped claims. Default: only when --claims is not given.",
        ),
    ] = None,
    out: Annotated[
        Path, typer.Option("--out", "-o", metavar="DIR", help="Report folder.")
    ] = Path("reports/audit"),
    formats: Annotated[
        str | None,
        typer.Option(
            "--format", metavar="md,html,json",
            help="Comma-separated report formats. Default: every available one.",
        ),
    ] = None,
    profile: Annotated[
        str, typer.Option("--profile", metavar="quick|ci|deep", help="Budget profile.")
    ] = DEFAULT_PROFILE,
    fail_on: Annotated[
        str,
        typer.Option(
            "--fail-on", metavar="refuted|inconclusive|never",
            help="Which verdicts give a failing exit code (1 REFUTED, 6 INCONCLUSIVE, "
            "3 ERROR).",
        ),
    ] = "never",
    seed: Annotated[
        int | None, typer.Option("--seed", metavar="N", help="Override the profile's seed.")
    ] = None,
    timings: _TimingsOption = False,
    force: Annotated[
        bool, typer.Option("--force", help="Run scenarios over the work budgets of "
                           "docs/limits.md (many trees, robots x steps), and --workers over "
                           "the cores, instead of refusing.")
    ] = False,
    sensitivity_runs: _SensitivityRunsOption = None,
    workers: _WorkersOption = None,
    scheduler: _SchedulerOption = None,
    where: _WhereOption = None,
) -> int:
    """Check every claim on every scenario and write the reports."""
    from apfcheck.fileio import check_out_dir
    from apfcheck.report.base import RENDERERS, get_renderer, parse_formats
    from apfcheck.report.write import FIGURES_DIR

    # Everything is validated before the first claim runs: bad input must not cost a run,
    # and the report folder is checked before anything is imported or loaded.
    settings = _verify_settings(profile, seed=seed, workers=workers, force=force,
                                scheduler=scheduler, sensitivity_runs=sensitivity_runs,
                                fail_on=fail_on)
    format_names = parse_formats(formats if formats is not None else ",".join(RENDERERS))
    shows_figures = any(getattr(get_renderer(f), "uses_figures", False) for f in format_names)
    check_out_dir(out, subfolder=FIGURES_DIR if shows_figures else None)
    if not claims_glob:
        raise InvalidArgument("claims-glob: expected a file pattern, got ''")
    where_items = _where_items(where or [])
    scenarios = _load_scenarios(scenario or [])
    from apfcheck.scenario import limits

    if not force:  # work that would obviously exceed memory or time is refused up front
        for s in scenarios.values():
            limits.check_verify_budget(s)

    collected = _selected_claims(claims, claims_glob, builtin, claims_id)
    if not collected:
        _say("no claims collected")
        return ExitCode.NO_CLAIMS
    if all(c.spec.unmet_needs(s) for c in collected for s in scenarios.values()):
        _say(
            f"no claims to run: none of the {len(collected)} selected applies to the "
            f"scenarios {', '.join(scenarios)} (their content lacks what the claims need)"
        )
        return ExitCode.NO_CLAIMS
    return _audit_and_report(collected, scenarios, settings, out=out, formats=format_names,
                             timings=timings, where=where_items, force=force,
                             workers=workers, scheduler=scheduler, fail_on=fail_on)


def _where_items(folders: list[Path]) -> list:
    """The sweeps and pavings of every ``--where`` folder, loaded (and checked) up front."""
    if not folders:
        return []
    from apfcheck.sweep.where import load_where

    items: list = []
    for folder in folders:
        items += load_where(folder)
    return items


def _audit_and_report(collected: list, scenarios: dict, settings, *, out: Path, formats,
                      timings: bool, where: list, force: bool, workers: int | None,
                      scheduler: str | None, fail_on: str) -> int:
    """Run the claims, write the reports (a partial set when the run stops early), print the
    summary and return the exit code."""
    from apfcheck.claims import run_claims
    from apfcheck.report import write_reports
    from apfcheck.report.write import OutputLock
    from apfcheck.scenario import limits

    lock = OutputLock(out)
    try:
        with lock:
            try:
                with limits.forced() if force else contextlib.nullcontext():
                    audit = _run_with_progress(run_claims, collected, scenarios, settings,
                                               workers=workers, scheduler=scheduler)
            except (KeyboardInterrupt, Exception) as exc:
                partial = getattr(exc, "partial_audit", None)
                if partial is None:
                    raise
                return _write_partial(partial, exc, out, formats, timings, write_reports)
            if not timings:
                audit = audit.without_timings()
            paths = write_reports(audit, out, formats, where=where)
    except BaseException:
        # Nothing written (a crash, Ctrl-C before any claim finished, a full disk): the
        # folders this run created go too, once the lock file is gone.
        lock.remove_if_unused()
        raise
    _print_summary(audit, paths)
    code = audit.exit_code(fail_on)  # type: ignore[arg-type]
    if code:
        _say(f"exit {code}: {_failure_reason(audit, code, fail_on)}")
    return code


def _failure_reason(audit, code: int, fail_on: str) -> str:  # type: ignore[no-untyped-def]

    counts = audit.summary()
    stops = audit.safety_stops()
    if code == ExitCode.ERROR and stops:
        shown = ", ".join(stops[:5]) + (f" and {len(stops) - 5} more" if len(stops) > 5 else "")
        return (f"stopped by the safety time limit (machine too slow or overloaded): {shown}; "
                "those runs are not verdicts, re-run on a quieter machine")
    if code == ExitCode.ERROR:
        errors = counts.get("ERROR", 0) + sum(
            1 for r in audit.results()
            if r.corrected is not None and r.corrected.status.value == "ERROR"
        )
        return (f"errors occurred ({errors} ERROR result{'s' * (errors != 1)}: the audit "
                "itself failed there, see the report)")
    if code == ExitCode.INCONCLUSIVE:
        return f"{counts.get('INCONCLUSIVE', 0)} INCONCLUSIVE under --fail-on {fail_on}"
    return f"{counts.get('REFUTED', 0)} REFUTED under --fail-on {fail_on}"


def _write_partial(partial, exc, out, format_names, timings, write_reports) -> int:  # type: ignore[no-untyped-def]
    """Write the claims that finished, marked incomplete; one line; exit 2 or 3."""
    interrupted = isinstance(exc, KeyboardInterrupt) or _STATE.signalled
    if not timings:
        partial = partial.without_timings()
    try:
        # No figures: they take a while to draw, and whoever pressed Ctrl-C is waiting.
        write_reports(partial, out, format_names, figures=False)
        wrote = f"the finished results are in {str(out)!r}, marked incomplete"
    except KeyboardInterrupt:
        wrote = "no report written (interrupted again)"
        interrupted = True
    if interrupted:
        _say(f"interrupted; {wrote}")
        return ExitCode.INTERRUPTED
    if os.environ.get("APFCHECK_DEBUG") == "1":
        traceback.print_exception(exc)
    _say(f"internal error: {type(exc).__name__}: {exc}; {wrote}")
    return ExitCode.ERROR


@scenario_app.command("show")
def scenario_show(
    name: Annotated[str, typer.Argument(metavar="NAME|FILE", help="Preset name or TOML file.")],
    annotated: Annotated[bool, typer.Option(
        "--annotated", help="Explain every key in a comment (type, unit, range, default); "
        "sampled start positions are shown commented out.")] = False,
    census: Annotated[bool, typer.Option(
        "--census", help="Print the census instead: for every key a check can read, whether "
        "the source text fixes it ([[fixed]], with the quote) or an assumption declares it "
        "(with the reading in force and what it cites), or neither.")] = False,
    variant: Annotated[str | None, typer.Option(
        "--variant", metavar="NAME", help="Apply the scenario's design variant NAME "
        "([[variants]]) first; the result is a new scenario that declares the departure.")
    ] = None,
) -> int:
    """Print a scenario as TOML (the output loads back unchanged)."""
    from apfcheck.errors import InvalidArgument
    from apfcheck.scenario import apply_variant, dumps_scenario, load_scenario

    if census and annotated:
        raise InvalidArgument("--census and --annotated print different things; give one")
    scenario = load_scenario(name)
    if variant is not None:
        try:
            scenario = apply_variant(scenario, variant)
        except KeyError:
            known = ", ".join(v.name for v in scenario.variants) or "none"
            raise InvalidArgument(f"--variant: scenario {scenario.name!r} has no variant "
                                  f"{variant!r} (variants: {known})") from None
    if census:
        from apfcheck.annotate import census_text
        from apfcheck.scenario.census import census as take_census

        text = census_text(take_census(scenario))
    elif annotated:
        from apfcheck.annotate import annotated_toml

        text = annotated_toml(scenario)
    else:
        text = dumps_scenario(scenario)
    sys.stdout.write(text if text.endswith("\n") else text + "\n")
    return 0


@scenario_app.command("check")
def scenario_check(
    file: Annotated[str, typer.Argument(metavar="FILE", help="Scenario TOML file.")],
) -> int:
    """Validate a scenario file and print a one-line summary."""
    from apfcheck.scenario import load_scenario

    s = load_scenario(file)
    robots, trees, fires = s.robots.count, len(s.trees), len(s.fires)
    typer.echo(f"ok: {_printable(s.name)} ({robots} robots, {trees} trees, {fires} fires)")
    return 0


# -- helpers -------------------------------------------------------------------------------


def _load_scenarios(refs: list[str]) -> dict[str, object]:
    from apfcheck.scenario import PRESETS, load_scenario

    scenarios: dict[str, object] = {}
    origin: dict[str, str] = {}
    for ref in dict.fromkeys(refs or PRESETS):
        s = load_scenario(ref)
        if s.name in scenarios:
            raise InvalidArgument(
                f"scenario: two scenarios are named {s.name!r} ({origin[s.name]!r} and {ref!r})"
            )
        scenarios[s.name] = s
        origin[s.name] = ref
    return scenarios


def _run_with_progress(run_claims, collected, scenarios, settings, *, workers, scheduler):  # type: ignore[no-untyped-def]
    from apfcheck.claims.parallel import default_workers
    from apfcheck.progress import progress_reporter

    def check_signal(done: int, total: int, label: str) -> None:
        # A Ctrl-C swallowed by a C extension (codac turns it into an ImportError) still
        # stops the run before the next claim.
        if _STATE.signalled:
            raise KeyboardInterrupt

    # A bar on a terminal, plain periodic lines on stderr otherwise (see apfcheck.progress).
    with progress_reporter("verify", None, unit="checks") as update:

        def progress(done: int, total: int, label: str) -> None:
            check_signal(done, total, label)
            update(done, total=total, info=_printable(label))

        return run_claims(collected, scenarios, settings, progress=progress,
                          workers=workers or default_workers(), scheduler=scheduler)


def _print_summary(audit, paths: list[Path]) -> None:  # type: ignore[no-untyped-def]
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    console = Console(highlight=False, width=None if sys.stdout.isatty() else 120)
    table = Table(title="apfcheck verify", title_justify="left")
    table.add_column("claim", no_wrap=True)
    for name in audit.scenarios:
        table.add_column(_printable(name))
    skipped = []
    for outcome in audit.claims:
        cells = [Text(outcome.spec.id)]
        for name in audit.scenarios:
            result = outcome.result_for(name)
            na = outcome.not_applicable_for(name)
            if result is not None:
                cells.append(Text(result.status.value, style=_STATUS_STYLE[result.status.value]))
            elif na is not None:
                # The missing tokens fit a cell; the full reasons follow the table.
                cells.append(Text(f"n/a ({', '.join(na.missing) or 'premise fails'})",
                                  style="dim"))
                skipped.append((outcome.spec.id, na))
            else:
                cells.append(Text("—", style="dim"))
        table.add_row(*cells)
    console.print(table)
    for claim_id, na in skipped:
        # One line per record, however long: soft wrap leaves it to the terminal.
        console.print(Text(f"n/a {claim_id} @ {na.scenario}: {na.reason}", style="dim"),
                      soft_wrap=True)
    counts = ", ".join(f"{n} {status}" for status, n in audit.summary().items() if n)
    console.print(Text(f"results: {counts}"))
    for path in paths:
        console.print(Text(f"wrote {_printable(path)}"))


try:
    _register_command_modules()
except KeyboardInterrupt:  # as at the imports above
    print("apfcheck: interrupted", file=sys.stderr)
    raise SystemExit(ExitCode.INTERRUPTED) from None
finally:
    if _IN_MAIN_THREAD:
        signal.signal(signal.SIGINT,
                      signal.SIG_DFL if _LOADING_SIGINT is None else _LOADING_SIGINT)


def _printable(text: object) -> str:
    r"""``text`` on one line (runs of whitespace, newlines too, become one space) and made safe
    for the terminal by :func:`apfcheck.textsafe.terminal_safe`, so a scenario name or message
    holding ESC, BEL or CR cannot drive it.

    Examples
    --------
    >>> _printable("a\x1b[2Jb\nc\x07")
    'a\\x1b[2Jb c\\x07'
    """
    from apfcheck.textsafe import terminal_safe

    return terminal_safe(" ".join(str(text).split()))


def _say(message: str) -> None:
    print(f"apfcheck: {_printable(message)}", file=sys.stderr)


class _State:
    """Whether SIGINT or SIGTERM arrived during :func:`run` (see ``_on_signal``)."""

    signalled = False


_STATE = _State()


def _on_signal(signum: int, frame: object) -> None:
    # SIGTERM (a time-out's kill) is treated as Ctrl-C: stop, write what finished, exit 2.
    _STATE.signalled = True
    raise KeyboardInterrupt


def _install_signal_handlers() -> dict[int, object]:
    if threading.current_thread() is not threading.main_thread():
        return {}
    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            previous[sig] = signal.signal(sig, _on_signal)
        except (ValueError, OSError):
            continue
    return previous


def _restore_signal_handlers(previous: dict[int, object]) -> None:
    for sig, handler in previous.items():
        signal.signal(sig, signal.SIG_DFL if handler is None else handler)  # type: ignore[arg-type]


def _usage_message(exc: typer.TyperException) -> str:
    ctx = getattr(exc, "ctx", None)
    hint = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
    # typer bundles its own click; the exception is recognised by its shape.
    if type(exc).__name__ == "NoSuchOption" and ctx is not None and getattr(
            exc, "option_name", None):
        # click's own guess may name an option of another command, or a far one; suggest
        # only this command's options, a prefix match first.
        options = sorted({o for p in ctx.command.get_params(ctx)
                          for o in (*p.opts, *p.secondary_opts) if o.startswith("-")})
        prefixed = [o for o in options if o.startswith(exc.option_name) and o.startswith("--")]
        close = prefixed or difflib.get_close_matches(exc.option_name, options, n=3, cutoff=0.6)
        guess = f" (did you mean {' or '.join(close)}?)" if close else ""
        return f"no such option {exc.option_name} for '{ctx.command_path}'{guess}{hint}"
    return f"{exc.format_message()}{hint}"


def run(argv: list[str] | None = None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``) and return the exit code.

    Bad input (an invalid scenario or argument, a claim file that fails to import, a usage
    error) prints one line ``apfcheck: error: ...`` and returns 4; so does a write the machine
    refuses (disk full: ``... no space left on device writing 'PATH'``).  An unexpected exception
    prints one line ``apfcheck: internal error: ...`` and returns 3; set
    ``APFCHECK_DEBUG=1`` to see its traceback.  Ctrl-C (or SIGTERM) at any point prints
    ``apfcheck: interrupted`` and returns 2; ``verify`` first writes the claims that
    finished, marked incomplete.

    Examples
    --------
    >>> run(["--version"])  # doctest: +ELLIPSIS
    apfcheck ...
    0
    """
    _STATE.signalled = False
    previous = _install_signal_handlers()
    try:
        try:
            rv = app(args=argv, prog_name="apfcheck", standalone_mode=False)
        except _INPUT_ERRORS as exc:
            if _STATE.signalled:
                raise KeyboardInterrupt from exc
            _say(f"error: {exc}")
            return ExitCode.USAGE
        except SafetyTimeLimit as exc:
            # Output that would depend on the machine's speed is not written at all.
            _say(f"{exc}; no report written")
            return ExitCode.ERROR
        except typer.Abort:
            raise KeyboardInterrupt from None
        except typer.TyperException as exc:
            # Usage errors (unknown option, bad value): click would exit 2, apfcheck documents 4.
            _say(f"error: {_usage_message(exc)}")
            return ExitCode.USAGE
        except KeyboardInterrupt:
            raise
        except OSError as exc:
            if _STATE.signalled:
                raise KeyboardInterrupt from exc
            if exc.errno not in _FULL_DISK:
                return _internal_error(exc)
            # A write the commands did not name themselves: still the machine's fault.
            where = f" writing {str(exc.filename)!r}" if exc.filename else ""
            _say(f"error: {_FULL_DISK[exc.errno]}{where}")
            return ExitCode.USAGE
        except Exception as exc:
            if _STATE.signalled:  # e.g. codac's "initialization failed" after a Ctrl-C
                raise KeyboardInterrupt from exc
            return _internal_error(exc)
        if rv == _TYPER_INTERRUPT:
            raise KeyboardInterrupt
        return rv if isinstance(rv, int) else 0
    except KeyboardInterrupt:
        try:
            _say("interrupted")
        except KeyboardInterrupt:
            pass
        return ExitCode.INTERRUPTED
    finally:
        _restore_signal_handlers(previous)


def _internal_error(exc: Exception) -> int:
    if os.environ.get("APFCHECK_DEBUG") == "1":
        traceback.print_exception(exc)
    _say(f"internal error: {type(exc).__name__}: {exc}")
    return ExitCode.ERROR


def main() -> None:
    """Console-script entry point: run the command line and exit with its code."""
    sys.exit(run())


if __name__ == "__main__":
    main()
