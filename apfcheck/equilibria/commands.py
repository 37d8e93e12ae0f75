"""The ``apfcheck equilibria`` command: certified critical points for one goal.

Parses and validates, calls :func:`find_critical_points`, prints a table and writes the
equilibria JSON (docs/json.md) atomically. No computation lives here.
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path
from typing import Annotated

import typer

from apfcheck.errors import InvalidArgument
from apfcheck.fileio import write_atomic

__all__ = ["register"]

#: Critical points listed in the text table; the rest are counted by type (all are in --json).
_SHOWN_POINTS = 40


def _atomic_write(target: Path, text: str) -> None:
    write_atomic(target, text.encode("utf-8"))


def _check_json_target(path: Path) -> Path:
    parent = path.parent if str(path.parent) else Path(".")
    if path.exists() and path.is_dir():
        raise InvalidArgument(f"json: is a directory, got json={str(path)!r}")
    if not parent.is_dir():
        raise InvalidArgument(f"json: no such directory {str(parent)!r}, got json={str(path)!r}")
    return path


def _table(report) -> None:
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"critical points of U, scenario {report.scenario}, goal "
                    f"({report.goal[0]:g}, {report.goal[1]:g})")
    for col in ("#", "type", "x", "y", "U", "eigenvalues", "certified", "re-checked"):
        t.add_column(col)
    shown = report.critical_points[:_SHOWN_POINTS]
    for i, cp in enumerate(shown, 1):
        kind = cp.type + (f" (ring r={cp.ring.radius:.6g})" if cp.ring else "")
        t.add_row(str(i), kind, f"{cp.point[0]:.9f}", f"{cp.point[1]:.9f}", f"{cp.U:.6g}",
                  ", ".join(f"{v:.4g}" for v in cp.hessian_eigenvalues),
                  "yes" if cp.certified else "no",
                  {True: "yes", False: "NO", None: "-"}[cp.revalidated])
    # Off a terminal (pipes, tests) rich would wrap at 80 columns and cut the coordinates.
    console = Console(file=sys.stdout, width=None if sys.stdout.isatty() else 160)
    console.print(t)
    hidden = len(report.critical_points) - len(shown)
    if hidden > 0:
        kinds = Counter(cp.type for cp in report.critical_points[_SHOWN_POINTS:])
        console.print(f"... and {hidden} more critical points ("
                      + ", ".join(f"{n} {k}" for k, n in sorted(kinds.items()))
                      + "); --json lists them all")
    console.print(f"index sum {report.index_sum}, boundary winding {report.boundary_winding}, "
                  f"complete: {str(report.complete).lower()}, undecided boxes "
                  f"{len(report.undecided)}")
    for note in report.notes:
        console.print(f"note: {note}")


def _scenario_beside(certificate: Path) -> Path:
    return certificate.with_name(f"{certificate.stem}.scenario.toml")


def _write_certificate(path: Path, scenario, goal: str, point, report) -> None:
    from apfcheck.certificates import critical_points_certificate

    # The certificate names the goal as the user did; a point is its two decimals.
    named = goal.strip() if goal.strip() == "dock" or goal.strip().startswith("fire:") \
        else (float(point[0]), float(point[1]))
    cert = critical_points_certificate(scenario, named, report)
    if not cert.written:
        print(f"certificate: none, {cert.reason}")
        return
    beside = _scenario_beside(path)
    _atomic_write(beside, cert.scenario_toml)
    _atomic_write(path, json.dumps(cert.document, separators=(",", ":")) + "\n")
    leaves = ", ".join(f"{n} {k}" for k, n in cert.leaves.items())
    from apfcheck import checker

    print(f"certificate: {path} ({leaves} leaves); check it with: "
          f"python {checker.__file__} {path} {beside}")


def register(app: typer.Typer) -> None:
    """Add the ``equilibria`` command to ``app``."""

    @app.command("equilibria")
    def equilibria(
        scenario: Annotated[str, typer.Option("--scenario", "-s",
                                              help="Preset name or scenario file.")],
        goal: Annotated[str, typer.Option("--goal", help="fire:K (1-based), dock, or X,Y.")],
        json_path: Annotated[Path | None, typer.Option("--json", help="Write the JSON here.")
                             ] = None,
        profile: Annotated[str, typer.Option("--profile", help="quick, ci or deep.")
                           ] = "quick",
        certificate: Annotated[Path | None, typer.Option(
            "--certificate", help="Write a certificate of the listing here (and the scenario "
                                  "it names beside it, as <stem>.scenario.toml), for "
                                  "apfcheck/checker.py.")] = None,
    ) -> None:
        """Certified critical points of one robot's potential for GOAL, with the scenario's
        static repellers; a completeness proof by interval branch and prune."""
        from apfcheck.fileio import check_out_file
        from apfcheck.settings import get_profile

        # Where the output goes is checked before anything is loaded or computed.
        target = _check_json_target(json_path) if json_path is not None else None
        if target is not None:
            check_out_file(target, option="json")
        if certificate is not None:
            check_out_file(certificate, option="certificate")
            check_out_file(_scenario_beside(certificate), option="certificate")
        settings = get_profile(profile)

        from apfcheck.equilibria.certify import find_critical_points
        from apfcheck.equilibria.goals import resolve_goal
        from apfcheck.scenario import load_scenario

        s = load_scenario(scenario)
        g = resolve_goal(s, goal)
        from apfcheck.progress import progress_reporter

        # The total number of boxes is unknown up front; the settled share of the arena is.
        with progress_reporter(f"equilibria {s.name}", 1.0, unit="% of the arena settled"
                               ) as update:
            report = find_critical_points(
                s, g, settings=settings,
                progress=lambda boxes, settled: update(settled, info=f"{boxes} boxes"))
        _table(report)
        if target is not None:
            _atomic_write(target, json.dumps(report.to_json_dict(), indent=2) + "\n")
        if certificate is not None:
            _write_certificate(certificate, s, goal, g, report)
