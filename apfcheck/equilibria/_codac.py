"""codac, wrapped so that its floating-point rounding mode stays inside interval code.

codac 2.1.2 switches the whole process to upward rounding (``fesetround``) when it computes,
and never switches back; its interval operations rely on that mode. Left alone, every later
float in the process rounds upward too: ``float("0.09")`` parses to a different double, scenario
numbers change, and unrelated checks drift. So this module triggers codac once, records the mode
it wants, restores round-to-nearest, and offers :func:`interval_rounding`, which enters codac's
mode for a block and always restores the caller's mode after it. Nothing else in apfcheck may
``import codac`` directly, and every codac call must run inside such a block.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import functools
from collections.abc import Callable, Iterator
from functools import cached_property
from typing import Any, TypeVar

__all__ = ["INTERVAL_MODE", "NEAREST", "codac", "interval_class", "interval_rounding",
           "with_interval_rounding"]

_libm = ctypes.CDLL(ctypes.util.find_library("m") or "libm.so.6")
_fegetround = _libm.fegetround
_fesetround = _libm.fesetround
_fesetround.argtypes = [ctypes.c_int]

#: FE_TONEAREST is 0 on every platform glibc supports (x86-64, aarch64).
NEAREST = 0

import codac  # noqa: E402  (must follow the rounding probes above)

codac.Interval(1.0) / codac.Interval(3.0)  # codac sets its rounding mode on first use
#: The rounding mode codac uses for its interval arithmetic (upward on x86-64).
INTERVAL_MODE = _fegetround()
_fesetround(NEAREST)

F = TypeVar("F", bound=Callable[..., Any])



@contextlib.contextmanager
def interval_rounding() -> Iterator[None]:
    """Run the block in codac's rounding mode, then restore the caller's.

    Re-entrant: nested blocks leave the mode as the outer block expects.

    Examples
    --------
    >>> with interval_rounding():
    ...     third = codac.Interval(1.0) / codac.Interval(3.0)
    >>> third.lb() < third.ub()           # a true enclosure of 1/3, not a point
    True
    >>> float("0.09") == 0.09              # and ordinary floats parse as usual again
    True
    """
    previous = _fegetround()
    if previous != INTERVAL_MODE:
        _fesetround(INTERVAL_MODE)
    try:
        yield
    finally:
        # codac may have switched the mode itself inside the block: always put it back.
        if _fegetround() != previous:
            _fesetround(previous)


def with_interval_rounding(func: F) -> F:
    """Decorate a function whose body calls codac."""

    # The same steps as :func:`interval_rounding`, inlined: this wrapper runs on every call of
    # every interval method, and a generator-based context manager costs more than the call.
    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        previous = _fegetround()
        if previous != INTERVAL_MODE:
            _fesetround(INTERVAL_MODE)
        try:
            return func(*args, **kwargs)
        finally:
            if _fegetround() != previous:
                _fesetround(previous)

    return wrapper  # type: ignore[return-value]


def interval_class(cls: type) -> type:
    """Wrap every method, static/class method and cached property of ``cls`` in codac's mode."""
    for name, attr in list(vars(cls).items()):
        if name.startswith("__"):
            continue
        if isinstance(attr, cached_property):
            wrapped = cached_property(with_interval_rounding(attr.func))
            wrapped.__set_name__(cls, name)
            setattr(cls, name, wrapped)
        elif isinstance(attr, staticmethod):
            setattr(cls, name, staticmethod(with_interval_rounding(attr.__func__)))
        elif isinstance(attr, classmethod):
            setattr(cls, name, classmethod(with_interval_rounding(attr.__func__)))
        elif callable(attr):
            setattr(cls, name, with_interval_rounding(attr))
    return cls
