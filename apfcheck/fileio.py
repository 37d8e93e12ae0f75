"""Atomic output files, and what a failed write says.

:func:`write_atomic` writes through a temporary file in the same folder, then renames it: a
reader (or an interrupted run) sees either the old file or the whole new one, never half.
Outputs are made 0644, to be read by others (``mkstemp`` creates files 0600).

:func:`storage_errors` turns the ``OSError`` of a write that the machine refused (disk full,
quota, read-only file system, I/O error) into :class:`~apfcheck.errors.OutputError`, one line
naming the file, so the command line exits 4 instead of reporting an internal error.

:func:`check_out_dir` and :func:`check_out_file` say, before any work, whether an output
folder or file can be written there, so a bad ``--out`` exits 4 before a run costs time.
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from apfcheck.errors import InvalidArgument, OutputError

__all__ = ["STORAGE_ERRNOS", "check_out_dir", "check_out_file", "storage_errors",
           "write_atomic"]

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


def check_out_dir(out: Path | str, *, subfolder: str | None = None,
                  option: str = "out") -> None:
    """Raise :class:`InvalidArgument` unless an output folder can be written at ``out``.

    Nothing is created: the check probes with a temporary entry that it removes.

    Parameters
    ----------
    out
        The output folder; it need not exist yet.
    subfolder
        Also require that ``out/subfolder`` is a real (not symlinked) writable folder, if it
        exists: a report's ``figures``.
    option
        Name of the option in the one-line message.

    Raises
    ------
    InvalidArgument
        ``out: ...`` naming the path: a dangling symlink, a file, an unwritable folder, a
        parent that is not a folder, a ``subfolder`` entry that is a symlink or a file.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     check_out_dir(Path(d) / "new" / "report")
    >>> check_out_dir("/proc/nope")
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: out: cannot create a folder in '/proc', got out='/proc/nope'
    """
    out = Path(out)
    shown = f"{option}={str(out)!r}"
    if out.is_symlink() and not out.exists():
        raise InvalidArgument(
            f"{option}: dangling symlink to {os.readlink(out)!r}, got {shown}"
        )
    if out.exists():
        if not out.is_dir():
            raise InvalidArgument(f"{option}: not a directory, got {shown}")
        _probe(out, option, shown)
        fig = out / subfolder if subfolder is not None else None
        if fig is not None and (fig.is_symlink() or fig.exists()):
            if fig.is_symlink():
                raise InvalidArgument(
                    f"{option}: {str(fig)!r} is a symlink; apfcheck writes {subfolder} only "
                    f"into a real folder, got {shown}"
                )
            if not fig.is_dir():
                raise InvalidArgument(f"{option}: {str(fig)!r} is not a directory, got {shown}")
            _probe(fig, option, shown)
        return
    existing = out.parent
    while True:
        if existing.is_symlink() and not existing.exists():
            raise InvalidArgument(
                f"{option}: {str(existing)!r} is a dangling symlink, got {shown}"
            )
        if existing.exists() or existing == existing.parent:
            break
        existing = existing.parent
    if not existing.is_dir():
        raise InvalidArgument(f"{option}: {str(existing)!r} is not a directory, got {shown}")
    _probe(existing, option, shown, create=True)


def check_out_file(path: Path | str, *, option: str) -> None:
    """Raise :class:`InvalidArgument` unless a file can be written at ``path`` (before work).

    The folder must exist and be writable; ``path`` must not be a folder or a dangling
    symlink.  Nothing is created.

    Examples
    --------
    >>> check_out_file("/proc/x.json", option="json")
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: json: cannot write into '/proc', got json='/proc/x.json'
    """
    path = Path(path)
    shown = f"{option}={str(path)!r}"
    parent = path.parent
    if path.is_symlink() and not path.exists():
        raise InvalidArgument(f"{option}: dangling symlink to {os.readlink(path)!r}, got {shown}")
    if path.is_dir():
        raise InvalidArgument(f"{option}: is a directory, expected a file path, got {shown}")
    if not parent.is_dir():
        raise InvalidArgument(f"{option}: no such directory {str(parent)!r}, got {shown}")
    _probe(parent, option, shown)


def _probe(folder: Path, option: str, shown: str, *, create: bool = False) -> None:
    # os.access is no test as root, and /proc refuses even root: try for real.
    try:
        probe = tempfile.mkdtemp(dir=folder, prefix=".apfcheck-probe-")
        os.rmdir(probe)
    except OSError as exc:
        what = "create a folder in" if create else "write into"
        why = f" ({STORAGE_ERRNOS[exc.errno]})" if exc.errno in STORAGE_ERRNOS else ""
        raise InvalidArgument(
            f"{option}: cannot {what} {str(folder)!r}{why}, got {shown}") from None
