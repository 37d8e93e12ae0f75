"""Writing reports to disk: draw the figures and render every format first, then replace
each file atomically.

This module owns the file system side of reporting.  Nothing is written unless every figure
was drawn and every format rendered, and each file appears whole or not at all (temp file in
the same folder + ``os.replace``), so a crash never leaves a half-written report.  Figures are
drawn once per run and shared by every renderer that shows them.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from apfcheck.errors import InvalidArgument
from apfcheck.report.base import get_renderer

if TYPE_CHECKING:
    from apfcheck.claims import AuditResult
    from apfcheck.report.figures import FigureSet

__all__ = ["FIGURES_DIR", "write_reports"]

#: Folder of figures inside the report folder.
FIGURES_DIR = "figures"


def write_reports(
    audit: AuditResult,
    out_dir: Path | str,
    formats: Sequence[str],
    *,
    figures: bool | FigureSet = True,
) -> list[Path]:
    """Render ``audit`` in each of ``formats`` and write the files into ``out_dir``.

    ``out_dir`` and ``out_dir/figures`` are created if needed.  When a format shows figures
    (``md``, ``html``), they are drawn once, written as ``figures/*.svg`` before the reports
    that reference them, and ``*.svg`` files left in ``figures/`` by an earlier run are
    removed, so a regenerated report never shows a stale figure.

    Parameters
    ----------
    audit
        The run to report.
    out_dir
        Report folder.
    formats
        Format names such as ``("md", "json")``.
    figures
        True to draw the figures (:func:`~apfcheck.report.figures.build_figures`), False to
        skip them (the reports then say so), or an already drawn
        :class:`~apfcheck.report.figures.FigureSet`.

    Returns
    -------
    list of Path
        The report files written, in the order of ``formats`` (figure files not included).

    Raises
    ------
    InvalidArgument
        If a format is unknown, ``formats`` is empty, or ``out_dir`` exists and is not a folder.
        Nothing is written in that case, nor when a renderer raises.
    """
    if isinstance(formats, str) or not formats:
        raise InvalidArgument(f"formats must be a non-empty sequence of names, got {formats!r}")
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise InvalidArgument(f"out: not a directory: {str(out_dir)!r}")
    renderers = [get_renderer(name) for name in dict.fromkeys(formats)]
    if not isinstance(figures, bool):
        from apfcheck.report.figures import FigureSet

        if not isinstance(figures, FigureSet):
            raise InvalidArgument(f"figures must be a bool or a FigureSet, got {figures!r}")
    figure_set = None
    if figures is not False and any(_uses_figures(r) for r in renderers):
        if figures is True:
            from apfcheck.report.figures import build_figures

            figure_set = build_figures(audit)
        else:
            figure_set = figures
    rendered = [
        (r.filename, r.render(audit, figures_dir=FIGURES_DIR, figures=figure_set)
         if _uses_figures(r) else r.render(audit, figures_dir=FIGURES_DIR))
        for r in renderers
    ]

    figures_path = out_dir / FIGURES_DIR
    figures_path.mkdir(parents=True, exist_ok=True)
    if figure_set is not None:
        files = figure_set.files()
        for filename, svg in files.items():
            _atomic_write(figures_path / filename, svg)
        for stale in figures_path.glob("*.svg"):
            if stale.name not in files:
                stale.unlink()
    written = []
    for filename, text in rendered:
        target = out_dir / filename
        _atomic_write(target, text)
        written.append(target)
    return written


def _uses_figures(renderer: object) -> bool:
    # Renderers registered by others keep the plain Renderer signature; only those that say
    # so receive the figures.
    return getattr(renderer, "uses_figures", False) is True


def _atomic_write(target: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        # mkstemp creates the file 0600; a report is meant to be read by others.
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
