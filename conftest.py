"""Repository-wide pytest hooks, for tests/ and the package doctests alike.

codac switches the C rounding mode to upward whenever it computes; apfcheck keeps that inside
``apfcheck.equilibria._codac.interval_rounding``. A test that leaves the mode changed would
silently alter every float parsed after it, so each test is checked here and fails if it leaks.

Kernels compiled for potentials other than the paper's are cached on disk
(``apfcheck.sim.kernel_cache``); a test run keeps them in a folder of its own, removed at the
end, unless ``APFCHECK_CACHE_DIR`` already says where (a CI may keep one between runs).
"""

import ctypes
import ctypes.util
import os
import shutil
import tempfile

import pytest

_libm = ctypes.CDLL(ctypes.util.find_library("m") or "libm.so.6")


@pytest.fixture(autouse=True)
def _rounding_mode_is_restored():
    before = _libm.fegetround()
    yield
    after = _libm.fegetround()
    if after != before:
        _libm.fesetround(before)
        pytest.fail(f"the test left the C rounding mode at {after} (was {before}); wrap codac "
                    "calls in apfcheck.equilibria._codac.interval_rounding()")


_OWN_CACHE: list[str] = []


def pytest_configure(config):
    if "APFCHECK_CACHE_DIR" not in os.environ:
        _OWN_CACHE.append(tempfile.mkdtemp(prefix="apfcheck-test-cache-"))
        os.environ["APFCHECK_CACHE_DIR"] = _OWN_CACHE[0]


def pytest_unconfigure(config):
    for folder in _OWN_CACHE:
        shutil.rmtree(folder, ignore_errors=True)
        if os.environ.get("APFCHECK_CACHE_DIR") == folder:
            del os.environ["APFCHECK_CACHE_DIR"]
