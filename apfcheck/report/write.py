"""Writing reports to disk: check the folder up front, render everything in memory, then
replace the whole report set at once.

This module owns the file system side of reporting:

- :func:`apfcheck.fileio.check_out_dir` says, before any work, whether a report folder can be
  written (creatable, a folder, writable, not a dangling symlink, ``figures/`` a writable
  folder);
- :func:`write_reports` renders every format and draws the figures first; only then does it
  write anything.  The new files are staged in a hidden folder inside the report folder; a
  single rename of that folder to ``.apfcheck-pending`` is the commit point, after which the
  files are moved into place (with Ctrl-C held back for those few renames) and the manifest
  ``.apfcheck-manifest.json`` is written last.  A run that dies after the commit point is
  finished by the next write into that folder, so a torn set is always repaired, and one that
  dies before it leaves the old set untouched;
- the manifest lists the files apfcheck wrote, with their SHA-256.  It is a hint, never an
  authority (anyone may edit it): a stale file of an earlier report set (a figure no longer
  drawn, a format not written this time) is deleted only if its name is one apfcheck
  generates (:data:`GENERATED_NAME`: ``report.<ext>`` or ``figures/<key>.svg``), it is listed
  there, unchanged since, a regular file, and reached through real folders (never through a
  symlink, neither the file nor its folder);
- a write the machine refuses (disk full, quota) is :class:`~apfcheck.errors.OutputError`
  naming the file; the old report set is then untouched;
- :class:`OutputLock` serialises runs on one folder: a second run exits 4 naming the pid that
  holds it.

Nothing here depends on the time of the run: the same audit gives the same bytes.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import shutil
import signal
import stat
import tempfile
import threading
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from apfcheck.errors import InvalidArgument
from apfcheck.fileio import check_out_dir, storage_errors
from apfcheck.report.base import REPORT_FILENAME, get_renderer

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: runs are not serialised there
    fcntl = None  # type: ignore[assignment]

if TYPE_CHECKING:
    from apfcheck.claims import AuditResult
    from apfcheck.report.figures import FigureSet
    from apfcheck.sweep.where import PhaseData

__all__ = [
    "FIGURES_DIR",
    "GENERATED_NAME",
    "LOCK_FILE",
    "MANIFEST_FILE",
    "OutputLock",
    "write_reports",
]

#: Folder of figures inside the report folder.
FIGURES_DIR = "figures"
#: The list of files apfcheck wrote into a report folder (see the module docstring).
MANIFEST_FILE = ".apfcheck-manifest.json"
#: Held (``flock``) while a run writes into a report folder; holds the pid; removed after.
LOCK_FILE = ".apfcheck.lock"
_PENDING = ".apfcheck-pending"
_STAGING_PREFIX = ".apfcheck-staging-"
#: Written into every SVG figure by :mod:`apfcheck.report.figures.plots`; lets a folder
#: written before manifests existed have its own stale figures cleaned up.
_LEGACY_SVG_MARK = "<dc:title>apfcheck</dc:title>"
#: File name of a figure: its key (lower-case letters, digits, dashes; see
#: :class:`~apfcheck.report.figures.RenderedFigure`) plus ``.svg``.
_FIGURE_FILENAME = re.compile(r"[a-z0-9][a-z0-9-]{0,199}\.svg")
#: The only names apfcheck writes into a report folder, and so the only ones it may delete
#: there, whatever a manifest lists: ``report.<ext>`` and ``figures/<key>.svg``.
GENERATED_NAME = re.compile(
    rf"{REPORT_FILENAME.pattern}|{FIGURES_DIR}/{_FIGURE_FILENAME.pattern}")
#: Said when a write fails before the commit point.
_OLD_SET_KEPT = "the report folder is left as it was"


# -- the lock ------------------------------------------------------------------------------


class OutputLock:
    """An exclusive ``flock`` on ``out/.apfcheck.lock`` for the time a run writes there.

    The folder is created if needed (record it with ``created``).  The lock file holds the
    pid of its holder and is removed on release, so a finished run leaves no trace; a second
    run on the same folder gets :class:`InvalidArgument` ``out: ... is locked by apfcheck pid
    N``.  Re-entrant within one process.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     with OutputLock(d):
    ...         with OutputLock(d):  # the same process may enter again
    ...             (Path(d) / LOCK_FILE).read_text() == str(os.getpid())
    True
    """

    #: Locks this process holds, by (pid, real path): a forked child holds none of them.
    _held: ClassVar[dict[tuple[int, str], int]] = {}
    _guard: ClassVar[threading.Lock] = threading.Lock()

    def __init__(self, out: Path | str) -> None:
        self.out = Path(out)
        self.created: list[Path] = []
        self._fd: int | None = None
        self._key: tuple[int, str] = (0, "")

    def __enter__(self) -> OutputLock:
        missing = []
        folder = self.out
        while not folder.exists() and folder != folder.parent:
            missing.append(folder)
            folder = folder.parent
        self.out.mkdir(parents=True, exist_ok=True)
        self.created = list(reversed(missing))
        self._key = (os.getpid(), os.path.realpath(self.out))
        with self._guard:
            if self._key in self._held:
                self._held[self._key] += 1
                return self
            self._fd = _acquire(self.out / LOCK_FILE, self.out)
            self._held[self._key] = 1
        return self

    def __exit__(self, *exc: object) -> None:
        with self._guard:
            self._held[self._key] -= 1
            if self._held[self._key]:
                return
            del self._held[self._key]
            if self._fd is not None:
                # Unlink while still holding the lock; a waiter that opened the old inode
                # notices (see _acquire) and retries on a fresh file.
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(self.out / LOCK_FILE)
                os.close(self._fd)
                self._fd = None

    def remove_if_unused(self) -> None:
        """Remove the folders this lock created, if they are still empty."""
        for folder in reversed(self.created):
            with contextlib.suppress(OSError):
                folder.rmdir()


def _acquire(path: Path, out: Path) -> int:
    with storage_errors(path, option="out"):
        return _acquire_once(path, out)


def _acquire_once(path: Path, out: Path) -> int:
    while True:
        flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
        fd = os.open(path, flags, 0o644)
        try:
            if fcntl is not None:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 32).decode("ascii", "replace").strip() or "unknown"
            os.close(fd)
            raise InvalidArgument(
                f"out: {str(out)!r} is locked by apfcheck pid {holder} (another run is "
                "writing its reports there); wait for it or choose another --out"
            ) from None
        try:
            same = os.fstat(fd).st_ino == os.stat(path, follow_symlinks=False).st_ino
        except FileNotFoundError:
            same = False
        if not same:  # the previous holder removed the file between our open and lock
            os.close(fd)
            continue
        try:
            os.ftruncate(fd, 0)
            os.write(fd, str(os.getpid()).encode("ascii"))
        except BaseException:
            os.close(fd)  # the flock goes with it
            raise
        return fd


# -- writing a report set -------------------------------------------------------------------


def write_reports(
    audit: AuditResult,
    out_dir: Path | str,
    formats: Sequence[str],
    *,
    figures: bool | FigureSet = True,
    where: Sequence[PhaseData] = (),
) -> list[Path]:
    """Render ``audit`` in each of ``formats`` and replace the report set in ``out_dir``.

    ``out_dir`` is created if needed.  When a format shows figures (``md``, ``html``), they
    are drawn once and written as ``figures/*.svg``; ``figures/`` exists only then.  Files
    of the previous report set that this one does not contain are removed (only files
    apfcheck wrote and nobody changed since; see the module docstring), so a regenerated
    report never shows a stale figure and never sits beside an older report of another
    format.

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
    where
        Diagrams for a "where it holds" section (:func:`apfcheck.sweep.where.load_where`):
        ``md`` and ``html`` show it and its SVGs are written as ``figures/where-N.svg``,
        listed in the manifest like the other figures.  Empty (the default): no section, and
        the reports are exactly those written without it.

    Returns
    -------
    list of Path
        The report files written, in the order of ``formats`` (figure files not included).

    Raises
    ------
    InvalidArgument
        If a format is unknown, ``formats`` is empty, ``out_dir`` cannot hold a report
        (:func:`~apfcheck.fileio.check_out_dir`), a figure's key is not lower-case letters,
        digits and dashes, or another run holds its lock.  Nothing is written in that case,
        nor when a renderer raises.
    OutputError
        If the machine refuses a write (disk full, quota: ``out: no space left on device
        writing 'DIR/report.html'; the report folder is left as it was``).  The old report
        set is untouched.
    """
    if isinstance(formats, str) or not formats:
        raise InvalidArgument(f"formats must be a non-empty sequence of names, got {formats!r}")
    out_dir = Path(out_dir)
    renderers = [get_renderer(name) for name in dict.fromkeys(formats)]
    if not isinstance(figures, bool):
        from apfcheck.report.figures import FigureSet

        if not isinstance(figures, FigureSet):
            raise InvalidArgument(f"figures must be a bool or a FigureSet, got {figures!r}")
    shows_figures = any(_uses_figures(r) for r in renderers)
    check_out_dir(out_dir, subfolder=FIGURES_DIR if shows_figures else None)
    figure_set = None
    if figures is not False and shows_figures:
        if figures is True:
            from apfcheck.report.figures import build_figures

            figure_set = build_figures(audit)
        else:
            figure_set = figures
    where = tuple(where)
    # Only md and html know the section; renderers registered by others keep their signature.
    files: dict[str, bytes] = {}
    for r in renderers:
        extra = {"where": where} if where and r.name in ("md", "html") else {}
        text = (r.render(audit, figures_dir=FIGURES_DIR, figures=figure_set, **extra)
                if _uses_figures(r) else r.render(audit, figures_dir=FIGURES_DIR))
        files[r.filename] = text.encode("utf-8")
    if figure_set is not None:
        for filename, svg in figure_set.files().items():
            files[f"{FIGURES_DIR}/{filename}"] = svg.encode("utf-8")
    if where and any(r.name == "md" for r in renderers):
        from apfcheck.report.markdown import where_file
        from apfcheck.report.where import svg as where_svg

        for i, d in enumerate(where):
            files[f"{FIGURES_DIR}/{where_file(i)}"] = (
                where_svg(d, uid=f"where-{i + 1}") + "\n").encode("utf-8")
    for name in files:
        # What apfcheck writes it must be able to recognise as its own when it goes stale.
        if not GENERATED_NAME.fullmatch(name):
            raise InvalidArgument(
                f"figures: a figure key must be lower-case letters, digits and dashes, got "
                f"{name.removeprefix(FIGURES_DIR + '/').removesuffix('.svg')!r}")

    with OutputLock(out_dir):
        _install(out_dir, files)
    return [out_dir / r.filename for r in renderers]


def _uses_figures(renderer: object) -> bool:
    # Renderers registered by others keep the plain Renderer signature; only those that say
    # so receive the figures.
    return getattr(renderer, "uses_figures", False) is True


def _install(out: Path, files: Mapping[str, bytes]) -> None:
    """Stage ``files`` (relative path -> bytes) and swap them in as one set (lock held)."""
    with storage_errors(out / _PENDING, option="out",
                        consequence="the next run into this folder completes that set"):
        _finish_pending(out)
    for leftover in out.glob(f"{_STAGING_PREFIX}*"):
        # A run that died before its commit point: its staging folder is garbage.
        if leftover.is_dir() and not leftover.is_symlink():
            shutil.rmtree(leftover, ignore_errors=True)
    with storage_errors(out, option="out", consequence=_OLD_SET_KEPT):
        staging = Path(tempfile.mkdtemp(dir=out, prefix=_STAGING_PREFIX))
    try:
        manifest = {name: hashlib.sha256(data).hexdigest() for name, data in files.items()}
        for name, data in {**files, MANIFEST_FILE: _manifest_bytes(manifest)}.items():
            # Named as the user will find it, not by the hidden staging folder.
            with storage_errors(out / name, option="out", consequence=_OLD_SET_KEPT):
                target = staging / name
                target.parent.mkdir(exist_ok=True)
                _write_file(target, data)
        os.chmod(staging, 0o755)
        _fsync_dir(staging)
        with _signals_held():
            os.rename(staging, out / _PENDING)  # the commit point
            _fsync_dir(out)
            with storage_errors(out, option="out", consequence=(
                    "the new report set is committed and the next run into this folder "
                    "moves it into place")):
                _finish_pending(out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def _finish_pending(out: Path) -> None:
    """Move a committed set from ``.apfcheck-pending`` into place; idempotent."""
    pending = out / _PENDING
    if not pending.is_dir() or pending.is_symlink():
        return
    try:
        manifest = _read_manifest(pending / MANIFEST_FILE)
    except (OSError, ValueError):
        manifest = None
    pending_fig = pending / FIGURES_DIR
    if manifest is None or pending_fig.is_symlink():
        # Not ours or damaged: never install it (a symlinked figures/ would move files from
        # elsewhere into the report folder).
        shutil.rmtree(pending, ignore_errors=True)
        return
    old = _old_manifest(out)
    if any("/" in name for name in manifest):
        fig = out / FIGURES_DIR
        if fig.is_symlink() or (fig.exists() and not fig.is_dir()):
            raise InvalidArgument(f"out: {str(fig)!r} is not a real folder")
        fig.mkdir(exist_ok=True)
    for name in manifest:
        source = pending / name
        if source.is_file() and not source.is_symlink():
            os.replace(source, out / name)
    for name, digest in old.items():
        if name not in manifest:
            _remove_if_ours(out, name, digest)
    fig = out / FIGURES_DIR
    if fig.is_dir() and not fig.is_symlink() and not any(fig.iterdir()):
        fig.rmdir()
    os.replace(pending / MANIFEST_FILE, out / MANIFEST_FILE)
    _fsync_dir(out)
    shutil.rmtree(pending, ignore_errors=True)


def _old_manifest(out: Path) -> dict[str, str | None]:
    """Files of the set now in ``out``: its manifest, or (no manifest yet) its own SVGs."""
    try:
        manifest = _read_manifest(out / MANIFEST_FILE)
    except (OSError, ValueError):
        manifest = None
    if manifest is not None:
        return dict(manifest)
    legacy: dict[str, str | None] = {}
    fig = out / FIGURES_DIR
    if fig.is_dir() and not fig.is_symlink():
        for path in fig.glob("*.svg"):
            if (_FIGURE_FILENAME.fullmatch(path.name) and path.is_file()
                    and not path.is_symlink()):
                with contextlib.suppress(OSError), open(path, encoding="utf-8",
                                                        errors="replace") as fh:
                    if _LEGACY_SVG_MARK in fh.read(4096):
                        legacy[f"{FIGURES_DIR}/{path.name}"] = None
    return legacy


_DIR_FD_OK = {os.open, os.stat, os.unlink} <= os.supports_dir_fd and hasattr(os, "O_NOFOLLOW")


def _remove_if_ours(out: Path, name: str, digest: str | None) -> None:
    """Delete ``out/name`` if it is a stale file of apfcheck's; otherwise leave it.

    Only a name apfcheck generates, only a regular file that still holds what apfcheck wrote
    (``digest``, or None for a legacy SVG already recognised by its content), reached
    through real folders: each step is opened relative to the last with ``O_NOFOLLOW``, so
    neither a symlinked ``figures/`` nor one swapped in meanwhile leads outside ``out``.
    """
    if not GENERATED_NAME.fullmatch(name) or not _DIR_FD_OK:
        return  # (without dir_fd support nothing stale is deleted: safe, if untidy)
    folder, _, leaf = name.rpartition("/")
    flags = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        dir_fd = os.open(out, flags)  # --out itself may be a symlink: the user chose it
    except OSError:
        return
    try:
        if folder:
            sub = os.open(folder, flags | os.O_NOFOLLOW, dir_fd=dir_fd)
            os.close(dir_fd)
            dir_fd = sub
        fd = os.open(leaf, os.O_RDONLY | os.O_NOFOLLOW | getattr(os, "O_NONBLOCK", 0)
                     | getattr(os, "O_CLOEXEC", 0), dir_fd=dir_fd)
        try:
            opened = os.fstat(fd)
            if not stat.S_ISREG(opened.st_mode):
                return
            if digest is not None:
                sha = hashlib.sha256()
                while chunk := os.read(fd, 1 << 20):
                    sha.update(chunk)
                if sha.hexdigest() != digest:
                    return  # changed since apfcheck wrote it: the user's now
        finally:
            os.close(fd)
        now = os.stat(leaf, dir_fd=dir_fd, follow_symlinks=False)
        if (now.st_dev, now.st_ino) == (opened.st_dev, opened.st_ino):
            os.unlink(leaf, dir_fd=dir_fd)
    except OSError:  # a symlink (ELOOP), not a folder, gone: nothing of apfcheck's to delete
        return
    finally:
        os.close(dir_fd)


def _read_manifest(path: Path) -> dict[str, str] | None:
    if path.is_symlink() or not path.is_file():
        return None
    doc = json.loads(path.read_text(encoding="utf-8"))
    files = doc.get("files") if isinstance(doc, dict) else None
    if not isinstance(files, dict):
        return None
    # Only names apfcheck generates; nothing else is ever moved or deleted, whatever a
    # manifest says.
    return {name: digest for name, digest in files.items()
            if isinstance(name, str) and GENERATED_NAME.fullmatch(name)
            and isinstance(digest, str)}


def _manifest_bytes(manifest: Mapping[str, str]) -> bytes:
    doc = {
        "written_by": "apfcheck",
        "about": "the files of this report set; apfcheck deletes only these when it "
                 "replaces the set",
        "files": dict(sorted(manifest.items())),
    }
    return (json.dumps(doc, indent=2) + "\n").encode("utf-8")


def _create(target: Path) -> int:
    return os.open(target, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0),
                   0o644)


def _write_file(target: Path, data: bytes) -> None:
    fd = _create(target)
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    # The umask may have narrowed the mode; a report is meant to be read by others.
    os.chmod(target, 0o644)


def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back for the few renames that install a set, then deliver."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            previous[sig] = signal.signal(sig, lambda signum, frame: caught.append(signum))
        except (ValueError, OSError):
            continue
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        for sig in caught[:1]:
            signal.raise_signal(sig)
