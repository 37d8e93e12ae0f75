"""Writing reports to disk: render every format first, then replace each file atomically.

This module owns the file system side of reporting.  Nothing is written unless every format
rendered, and each file appears whole or not at all (temp file in the same folder +
``os.replace``), so a crash never leaves a half-written report.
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

__all__ = ["FIGURES_DIR", "write_reports"]

#: Folder of figures inside the report folder.
FIGURES_DIR = "figures"


def write_reports(audit: AuditResult, out_dir: Path | str, formats: Sequence[str]) -> list[Path]:
    """Render ``audit`` in each of ``formats`` and write the files into ``out_dir``.

    ``out_dir`` and ``out_dir/figures`` are created if needed.

    Parameters
    ----------
    audit
        The run to report.
    out_dir
        Report folder.
    formats
        Format names such as ``("md", "json")``.

    Returns
    -------
    list of Path
        The files written, in the order of ``formats``.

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
    rendered = [(r.filename, r.render(audit, figures_dir=FIGURES_DIR)) for r in renderers]

    (out_dir / FIGURES_DIR).mkdir(parents=True, exist_ok=True)
    written = []
    for filename, text in rendered:
        target = out_dir / filename
        _atomic_write(target, text)
        written.append(target)
    return written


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
