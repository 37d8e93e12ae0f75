"""Repository-wide pytest hooks, for tests/ and the package doctests alike.

codac switches the C rounding mode to upward whenever it computes; apfcheck keeps that inside
``apfcheck.equilibria._codac.interval_rounding``. A test that leaves the mode changed would
silently alter every float parsed after it, so each test is checked here and fails if it leaks.
"""

import ctypes
import ctypes.util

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
