"""Run numerics under IEEE round-to-nearest, whatever another library left behind.

Importing codac (interval arithmetic) switches the process's floating-point rounding mode to
upward and leaves it so.  Under that mode every float operation of the simulator, and even
CPython's float repr/parse used to write scenario TOML, rounds differently, so a run would
depend on which modules happened to be imported first.  :func:`round_to_nearest` restores the
default mode for the duration of a block and puts the previous mode back afterwards.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
from collections.abc import Iterator

__all__ = ["current_rounding", "round_to_nearest"]

_FE_TONEAREST = 0


def _load_libm():
    name = ctypes.util.find_library("m")
    if name is None:
        return None
    try:
        lib = ctypes.CDLL(name)
        lib.fegetround.restype = ctypes.c_int
        lib.fesetround.argtypes = [ctypes.c_int]
        lib.fesetround.restype = ctypes.c_int
        return lib
    except (OSError, AttributeError):
        return None


_LIBM = _load_libm()


def current_rounding() -> int | None:
    """The C rounding mode (``fegetround()``; 0 is round-to-nearest), or None if unknown.

    Examples
    --------
    >>> with round_to_nearest():
    ...     current_rounding() in (0, None)
    True
    """
    return None if _LIBM is None else int(_LIBM.fegetround())


@contextlib.contextmanager
def round_to_nearest() -> Iterator[None]:
    """Context manager: round-to-nearest inside, the caller's rounding mode restored after."""
    if _LIBM is None:
        yield
        return
    previous = _LIBM.fegetround()
    if previous != _FE_TONEAREST:
        _LIBM.fesetround(_FE_TONEAREST)
    try:
        yield
    finally:
        if previous != _FE_TONEAREST:
            _LIBM.fesetround(previous)
