"""``apfcheck init``: registered on the CLI through ``register(app)``; imports nothing heavy.

It prints every path through :func:`apfcheck.textsafe.terminal_safe`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

__all__ = ["register"]


def register(app: typer.Typer) -> None:
    """Add the ``init`` command to ``app``."""

    @app.command("init")
    def init(
        directory: Annotated[Path, typer.Argument(help="Folder to create (must not exist, "
                                                       "or be empty).")],
    ) -> int:
        """Scaffold an audit project: a scenario, a proofs/ file with one claim, a README."""
        import shlex

        from apfcheck.init import scaffold
        from apfcheck.textsafe import terminal_safe

        # Paths are user text: ESC, U+202E and the like are shown as escapes, never raw (they
        # could drive the terminal or reorder the line) and never dropped (the path shown
        # would not be the one written).
        for path in scaffold(directory):
            typer.echo(f"wrote {terminal_safe(path)}")
        typer.echo(f"next: cd {terminal_safe(shlex.quote(str(directory)))} && apfcheck "
                   "scenario check scenario.toml")
        return 0
