"""``apfcheck falsify``: search for a replayable counterexample to one monitored property."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from apfcheck.errors import InvalidArgument

__all__ = ["parse_gain_bounds", "register"]


def parse_gain_bounds(text: str | None) -> dict[str, tuple[float, float]] | None:
    """Parse ``--gain-bounds`` (``"k_att=0.5:2,k_rep=0.15:0.6"``) into ``{gain: (lo, hi)}``.

    Examples
    --------
    >>> parse_gain_bounds("k_rep=0.1:0.6")
    {'k_rep': (0.1, 0.6)}
    >>> parse_gain_bounds("k_rep=0.6")
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: --gain-bounds: expected GAIN=LO:HI[,...], got 'k_rep=0.6'
    """
    if text is None:
        return None
    out: dict[str, tuple[float, float]] = {}
    for part in (p.strip() for p in text.split(",")):
        name, _, rng = part.partition("=")
        lo, sep, hi = rng.partition(":")
        try:
            if not (name.strip() and sep):
                raise ValueError
            out[name.strip()] = (float(lo), float(hi))
        except ValueError:
            raise InvalidArgument(f"--gain-bounds: expected GAIN=LO:HI[,...], "
                                  f"got {text!r}") from None
    return out


def register(app: typer.Typer) -> None:
    """Add ``falsify`` to the apfcheck command line."""

    @app.command("falsify")
    def falsify_command(
        property: Annotated[str, typer.Option("--property", "-p", metavar="NAME",
                                              help="Monitored property: robot_overlap, "
                                              "collision, tree_entry, battery, arena, "
                                              "fires_out, dock_within, stuck, "
                                              "robotarium_errors.")],
        scenario: Annotated[str, typer.Option("--scenario", "-s", metavar="NAME|FILE",
                                              help="Base scenario to perturb.")],
        examples: Annotated[int, typer.Option("--examples", help="Scenarios to try.")] = 50,
        out: Annotated[Path, typer.Option("--out", metavar="DIR",
                                          help="Folder for the counterexample TOML.")
                       ] = Path("counterexamples"),
        seed: Annotated[int, typer.Option("--seed", help="Search seed.")] = 0,
        steps: Annotated[int | None, typer.Option("--steps", help="Main-loop steps of each "
                                                  "drawn scenario.")] = None,
        vary: Annotated[str, typer.Option("--vary", help="Comma-separated: starts, battery, "
                                          "trees, gains, dt, robots.")] = "starts,battery",
        engine: Annotated[str | None, typer.Option(
            "--engine", metavar="apfcheck|robotarium",
            help="Who moves the robots (default: the scenario's sim.engine); robotarium "
                 "needs the [robotarium] extra.")] = None,
        workers: Annotated[int | None, typer.Option(
            "--workers", metavar="N", help="Spread the search over N Dask tasks with seeds "
            "SEED..SEED+N-1 (a LocalCluster unless --scheduler).")] = None,
        scheduler: Annotated[str | None, typer.Option(
            "--scheduler", metavar="ADDRESS", help="Dask scheduler of an existing cluster.")
        ] = None,
        gain_bounds: Annotated[str | None, typer.Option(
            "--gain-bounds", metavar="GAIN=LO:HI,...",
            help="Bounds of the gains drawn by --vary gains, e.g. 'k_att=0.5:2,k_rep=0.15:0.6' "
            "(0 < LO <= HI). Default: half to twice the scenario's value.")] = None,
    ) -> None:
        """Search for a scenario that violates PROPERTY; write it shrunk as a scenario TOML.

        A margin of exactly 0 (bodies touching) is not a violation, except for battery,
        which is violated when the level reaches 0.
        """
        from apfcheck.fileio import check_out_dir

        # Where the output goes is checked before anything is loaded or computed.
        check_out_dir(out)

        from apfcheck.falsify.search import (
            PROPERTIES,
            describe_property,
            falsify,
            write_counterexample,
        )
        from apfcheck.falsify.strategies import VARY, validate_gain_bounds
        from apfcheck.progress import progress_reporter
        from apfcheck.scenario import load_scenario

        if property not in PROPERTIES:
            raise InvalidArgument(f"--property: expected one of {', '.join(PROPERTIES)}, "
                                  f"got {property!r}")
        parts = tuple(v.strip() for v in vary.split(",") if v.strip())
        bad = [v for v in parts if v not in VARY]
        if bad or not parts:
            raise InvalidArgument(f"--vary: expected names from {', '.join(VARY)}, got {vary!r}")
        if examples < 1:
            raise InvalidArgument(f"--examples: expected a positive integer, got {examples}")
        if out.exists() and not out.is_dir():
            raise InvalidArgument(f"--out: not a folder, got {str(out)!r}")
        declared = parse_gain_bounds(gain_bounds)
        if declared is not None and "gains" not in parts:
            raise InvalidArgument(f"--gain-bounds: only used with --vary gains, "
                                  f"got --vary {vary!r}")

        base = load_scenario(scenario)
        typer.echo(f"property {describe_property(property)}")
        if "gains" in parts:
            bounds = validate_gain_bounds(declared, base)
            typer.echo("gain bounds: " + ", ".join(f"{g} in [{lo:g}, {hi:g}]"
                                                   for g, (lo, hi) in bounds.items()))

        if workers is not None or scheduler is not None:
            if declared is not None:
                # The campaign's tasks draw within the default bounds only.
                raise InvalidArgument("--gain-bounds: not supported with --workers/--scheduler "
                                      "(the campaign draws within the default bounds)")
            from apfcheck.falsify.campaign import falsify_campaign_cli

            result = falsify_campaign_cli(property, base, workers=workers, scheduler=scheduler,
                                          examples=examples, seed=seed, steps=steps,
                                          vary=parts, out=out, engine=engine)
        else:
            with progress_reporter(f"falsify {property}", examples, unit="examples") as update:
                def progress(tried: int, budget: int, best: float) -> None:
                    phase = "searching" if tried <= budget else "shrinking"
                    update(min(tried, budget), info=f"{phase}, best margin so far {best:.6g}")

                result = falsify(property, base, max_examples=examples, seed=seed,
                                 steps=steps, vary=parts, gain_bounds=declared,
                                 progress=progress, engine=engine)
        if not result.found:
            typer.echo(f"no counterexample to {property!r} in {examples} scenarios near "
                       f"{base.name!r} (varying {', '.join(parts)}; seed {seed}); this does not "
                       "show that none exists")
            return
        path = write_counterexample(result, out)
        m = result.counterexample.monitor
        typer.echo(f"counterexample to {property!r}: margin {m.margin:.6g} at step {m.step}, "
                   f"robots {[r + 1 for r in m.robots]} (numbered from 1; "
                   "`apfcheck simulate --json` numbers from 0)")
        from apfcheck.textsafe import terminal_safe

        shown = terminal_safe(path)  # user text: never raw on the terminal (docs/limits.md)
        typer.echo(f"wrote {shown} (replay: apfcheck simulate --scenario {shown})")
