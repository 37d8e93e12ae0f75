"""apfcheck.fileio: an atomic write that the machine refuses is a one-line OutputError and
leaves the old file."""

import errno
import os

import pytest

from apfcheck import fileio
from apfcheck.errors import OutputError


@pytest.fixture
def full_disk(monkeypatch):
    """Every temporary file write_atomic creates is opened on /dev/full (ENOSPC on write)."""
    if not os.path.exists("/dev/full"):
        pytest.skip("needs /dev/full")
    real_open = os.open

    def open_(path, flags, mode=0o777, *, dir_fd=None):
        if str(path).endswith(".tmp"):
            os.close(real_open(path, flags, mode, dir_fd=dir_fd))  # the temp file exists
            return real_open("/dev/full", os.O_WRONLY)
        return real_open(path, flags, mode, dir_fd=dir_fd)

    monkeypatch.setattr(os, "open", open_)


def test_a_full_disk_keeps_the_old_file_and_names_the_target(tmp_path, full_disk):
    target = tmp_path / "eq.json"
    target.write_bytes(b"old")
    with pytest.raises(OutputError) as caught:
        fileio.write_atomic(target, b"x" * 100_000, option="json")
    assert caught.value.errno == errno.ENOSPC
    assert str(caught.value) == (f"json: no space left on device writing {str(target)!r}; "
                                 "the file is left as it was")
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["eq.json"]  # no temporary left


def test_other_os_errors_are_not_disguised():
    with pytest.raises(PermissionError), fileio.storage_errors("x"):
        raise PermissionError(errno.EACCES, "Permission denied")
