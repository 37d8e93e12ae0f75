"""Which generated force module the simulator kernels compile against.

:mod:`apfcheck.sim.kernels` reads :func:`force_module` once, at import. It is the checked-in
:mod:`apfcheck.sim._force_generated` (the paper's potential) unless
:mod:`apfcheck.sim.kernel_cache` is loading a copy of the kernels for another potential
family, in which case ``PENDING`` holds that family's generated module for the duration, and
``PENDING_ON_DISK`` says whether that copy and its force were loaded from files of their own
(its cache folder), so numba may cache what it compiles next to them.
"""

from __future__ import annotations

PENDING = None
PENDING_ON_DISK = False


def force_module():
    """The force module for the kernels being imported."""
    if PENDING is not None:
        return PENDING
    from apfcheck.sim import _force_generated

    return _force_generated


def numba_may_cache() -> bool:
    """Whether numba may cache the kernels being imported on disk: the paper's own (keyed by
    this package's files), or a copy loaded from its own cache folder."""
    return PENDING is None or PENDING_ON_DISK
