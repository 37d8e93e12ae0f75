"""Euclidean norms in the plane that neither overflow nor underflow, at the cost of a plain one.

The simulator, its generated force code, the safety filters and the reference replay all take
``sqrt(dx*dx + dy*dy)``: it is cheaper than ``hypot`` and it is what numpy's ``norm``
computes, so results stay bit-identical to the published script's.  But the square
overflows once a component passes about 1.3e154 (``k_att = 1e200`` made every velocity
``vmax / inf = 0`` and froze the robots) and underflows below about 1.5e-154.  The helpers
here keep the plain expression, bit for bit, whenever the sum of squares is a normal finite
number, and only then fall back to ``hypot``, which scales.  They are plain Python; the
modules that compile with numba call :func:`register_with_numba` so compiled code can call
them too.  This module owns no other arithmetic.
"""

from __future__ import annotations

import functools
import math
import sys

import numpy as np

__all__ = ["norm2", "norm2_pow", "norm_from_squares", "pair_norms", "register_with_numba",
           "row_norms"]

_TINY = sys.float_info.min  # smallest normal double: below it the sum has lost precision
_HUGE = sys.float_info.max


def norm_from_squares(s, dx, dy):
    """``sqrt(s)`` for ``s = dx**2 + dy**2`` as the caller computed it; ``hypot(dx, dy)``
    when that sum overflowed or underflowed.

    The caller's own ``s`` is kept so that the ordinary path is exactly the caller's former
    ``sqrt(s)``, however it squared (``dx*dx`` or ``dx**2``).  A NaN ``s`` stays NaN.

    Examples
    --------
    >>> norm_from_squares(25.0, 3.0, 4.0)
    5.0
    >>> norm_from_squares(math.inf, 1e200, 1e199)  # the sum overflowed
    1.004987562112089e+200
    >>> norm_from_squares(0.0, 1e-170, 0.0)  # the sum underflowed
    1e-170
    """
    if _TINY <= s <= _HUGE or s != s:
        return math.sqrt(s)
    return math.hypot(dx, dy)


def norm2(dx, dy):
    """``sqrt(dx*dx + dy*dy)`` bit for bit where the sum of squares is normal, else ``hypot``.

    Examples
    --------
    >>> norm2(3.0, 4.0)
    5.0
    >>> norm2(1e200, 0.0)
    1e+200
    >>> norm2(0.0, 0.0)
    0.0
    """
    return norm_from_squares(dx * dx + dy * dy, dx, dy)


def norm2_pow(a, b):
    """``sqrt(a**2 + b**2)`` squared with ``**``, as the generated force code always squared,
    bit for bit where that sum is normal, else ``hypot``.

    ``**`` and ``*`` round differently now and then in Python (``x**2`` is the C library's
    ``pow``), so the printed code keeps its ``**``.  On Python floats ``**`` raises
    OverflowError where ``*`` gives inf; that is caught here.  Compiled by numba (see
    :func:`register_with_numba`), ``**`` cannot raise and the same sum is used.

    Examples
    --------
    >>> norm2_pow(3.0, 4.0)
    5.0
    >>> norm2_pow(-1e200, 0.0)
    1e+200
    """
    try:
        s = a ** 2 + b ** 2
    except OverflowError:
        return math.hypot(a, b)
    return norm_from_squares(s, a, b)


def row_norms(u) -> np.ndarray:
    """Norm of every row of ``u`` (N, 2), or along the last axis of (..., 2): as
    :func:`pair_norms` of its two columns.

    Examples
    --------
    >>> row_norms(np.array([[3.0, 4.0], [1e200, 0.0], [0.0, -1e-170]])).tolist()
    [5.0, 1e+200, 1e-170]
    """
    u = np.asarray(u, dtype=float)
    return pair_norms(u[..., 0], u[..., 1])


def pair_norms(x, y) -> np.ndarray:
    """Elementwise norm of arrays ``x`` and ``y``: ``sqrt(x*x + y*y)`` bit for bit where the
    sum of squares is normal, ``np.hypot`` where it overflowed or underflowed.

    Examples
    --------
    >>> pair_norms(np.array([3.0, 1e200]), np.array([4.0, 0.0])).tolist()
    [5.0, 1e+200]
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    with np.errstate(over="ignore", under="ignore"):  # what overflows is redone below
        s = x * x + y * y
        out = np.array(np.sqrt(s))
        bad = (s > _HUGE) | (s < _TINY)  # NaN compares False: it stays NaN, as sqrt gave it
        if bad.any():
            out[bad] = np.hypot(x[bad], y[bad])
    return out


@functools.cache
def register_with_numba() -> None:
    """Let numba-compiled code call :func:`norm_from_squares`, :func:`norm2` and
    :func:`norm2_pow`.

    They stay plain Python functions for Python callers (numba is optional and slow to
    import, so this module does not import it).  Called once by each module that compiles,
    before it compiles; repeated calls do nothing.

    Examples
    --------
    >>> register_with_numba()
    >>> norm2(3.0, 4.0)  # still the plain function here
    5.0
    """
    from numba.extending import overload, register_jitable

    register_jitable(norm_from_squares)
    register_jitable(norm2)

    @overload(norm2_pow)
    def _norm2_pow(a, b):
        # Compiled, ** overflows to inf instead of raising: no try block in the hot loop.
        def impl(a, b):
            return norm_from_squares(a ** 2 + b ** 2, a, b)
        return impl
