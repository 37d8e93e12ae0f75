"""Atomic output files: written through a temporary file in the same folder, then renamed.

A reader (or an interrupted run) sees either the old file or the whole new one, never half.
Outputs are made 0644, to be read by others (``mkstemp`` creates files 0600).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from apfcheck.errors import InvalidArgument

__all__ = ["write_atomic"]


def write_atomic(target: Path | str, data: bytes) -> None:
    """Write ``data`` to ``target`` atomically, mode 0644.

    Raises
    ------
    InvalidArgument
        If the folder of ``target`` does not exist.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> write_atomic(d / "x.txt", b"hello")
    >>> (d / "x.txt").read_bytes(), oct((d / "x.txt").stat().st_mode & 0o777)
    (b'hello', '0o644')
    """
    target = Path(target)
    if not target.parent.is_dir():
        raise InvalidArgument(f"output folder does not exist: {str(target.parent)!r}")
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
