"""Atomic output files, and what a failed write says.

:func:`write_atomic` writes through a temporary file in the same folder, then renames it: a
reader (or an interrupted run) sees either the old file or the whole new one, never half.
Outputs are made 0644, to be read by others (``mkstemp`` creates files 0600).

:func:`storage_errors` turns the ``OSError`` of a write that the machine refused (disk full,
quota, read-only file system, I/O error) into :class:`~apfcheck.errors.OutputError`, one line
naming the file, so the command line exits 4 instead of reporting an internal error.
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from apfcheck.errors import InvalidArgument, OutputError

__all__ = ["STORAGE_ERRNOS", "storage_errors", "write_atomic"]

#: ``errno`` values of a write the machine refused, with the words a message uses for them.
#: Any other ``OSError`` is left alone: it may be a bug of apfcheck's, not the machine's.
STORAGE_ERRNOS: dict[int, str] = {
    errno.ENOSPC: "no space left on device",
    errno.EDQUOT: "disk quota exceeded",
    errno.EFBIG: "file too large for the file system",
    errno.EROFS: "read-only file system",
    errno.EIO: "input/output error",
}


@contextlib.contextmanager
def storage_errors(path: Path | str, *, option: str | None = None,
                   consequence: str = "") -> Iterator[None]:
    """Re-raise an ``OSError`` of :data:`STORAGE_ERRNOS` as a one-line :class:`OutputError`.

    Parameters
    ----------
    path
        The file being written, as the user knows it (not a hidden temporary name).
    option
        Option the path came from (``out``, ``json``), put in front of the message.
    consequence
        What it means for the user, appended after ``"; "``
        (e.g. ``"the report folder is left as it was"``).

    Examples
    --------
    >>> with storage_errors("r/report.md", option="out"):
    ...     raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    Traceback (most recent call last):
    ...
    apfcheck.errors.OutputError: out: no space left on device writing 'r/report.md'
    """
    try:
        yield
    except OutputError:
        raise
    except OSError as exc:
        what = STORAGE_ERRNOS.get(exc.errno)  # type: ignore[arg-type]
        if what is None:
            raise
        message = f"{option + ': ' if option else ''}{what} writing {str(path)!r}"
        if consequence:
            message += f"; {consequence}"
        raise OutputError(message, errno=exc.errno) from exc


def write_atomic(target: Path | str, data: bytes, *, option: str | None = None) -> None:
    """Write ``data`` to ``target`` atomically, mode 0644.

    Parameters
    ----------
    target
        The file to write or replace.
    data
        Its new content.
    option
        Option ``target`` came from, named in an error message.

    Raises
    ------
    InvalidArgument
        If the folder of ``target`` does not exist.
    OutputError
        If the machine refuses the write (:data:`STORAGE_ERRNOS`, e.g. the disk is full);
        ``target`` is then left as it was.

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
    with storage_errors(target, option=option, consequence="the file is left as it was"):
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.",
                                   suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            os.chmod(tmp, 0o644)
            os.replace(tmp, target)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
