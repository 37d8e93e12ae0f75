"""The on-disk kernel cache: where it lives, what keys it, and that it cannot lie."""

import numba

from apfcheck.sim.kernel_cache import _prepare, cache_root, kernel_folder


def test_cache_root_follows_apfcheck_cache_dir_then_xdg(tmp_path, monkeypatch):
    monkeypatch.setenv("APFCHECK_CACHE_DIR", str(tmp_path / "own"))
    assert cache_root() == tmp_path / "own"
    monkeypatch.setenv("APFCHECK_CACHE_DIR", "")  # empty: no disk cache at all
    assert cache_root() is None and kernel_folder("source") is None
    monkeypatch.delenv("APFCHECK_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert cache_root() == tmp_path / "apfcheck"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/path")  # invalid per the XDG spec
    assert cache_root() == cache_root().home() / ".cache" / "apfcheck"


def test_folder_is_keyed_by_the_force_and_the_versions(tmp_path, monkeypatch):
    monkeypatch.setenv("APFCHECK_CACHE_DIR", str(tmp_path))
    a, b = kernel_folder("force a"), kernel_folder("force b")
    assert a.parent == b.parent == tmp_path / "kernels" and a != b
    assert a == kernel_folder("force a")
    assert a.name.split("-")[1] == b.name.split("-")[1]  # same environment
    monkeypatch.setattr(numba, "__version__", "0.0.0")
    c = kernel_folder("force a")
    assert c.name.split("-")[0] == a.name.split("-")[0] and c != a


def test_a_tampered_file_is_replaced_and_a_right_one_left_alone(tmp_path):
    files = {"force.py": b"FORCE = 1\n", "kernels.py": b"KERNELS = 1\n"}
    assert _prepare(tmp_path / "k", files)
    right = tmp_path / "k" / "kernels.py"
    before = right.stat().st_mtime_ns
    (tmp_path / "k" / "force.py").write_bytes(b"import os  # not what was hashed\n")
    assert _prepare(tmp_path / "k", files)
    assert (tmp_path / "k" / "force.py").read_bytes() == files["force.py"]
    assert right.stat().st_mtime_ns == before  # numba < 0.61 keys its index by mtime


def test_an_unwritable_cache_means_compiling_in_memory(tmp_path, monkeypatch):
    (tmp_path / "k").write_text("a file where the cache folder should be")
    assert not _prepare(tmp_path / "k" / "sub", {"force.py": b"x\n"})
    monkeypatch.setenv("APFCHECK_CACHE_DIR", str(tmp_path / "k"))
    # load_kernels then compiles in memory, as before the cache existed.
    assert kernel_folder("force") is not None
    assert not _prepare(kernel_folder("force"), {"force.py": b"x\n"})
