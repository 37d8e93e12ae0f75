"""The limits of sweeps, their caches, pavings and the ``where`` readers, as data.

Each limit is one module constant, read from here by :mod:`apfcheck.sweep.params`,
:mod:`apfcheck.sweep.run`, :mod:`apfcheck.sweep.where` and :mod:`apfcheck.sweep.commands`;
``docs/limits.md`` lists every one with its value (a unit test compares the two). Nothing here
runs or reads anything.
"""

from __future__ import annotations

__all__ = ["MAX_CACHE_ENTRY_BYTES", "MAX_INTEGER_PARAM", "MAX_POINTS", "MAX_WHERE_FILE_BYTES",
           "SCHEDULER_TIMEOUT_S"]

#: Largest number of points one sweep may ask for (a typo like ``0:1:1e6`` must not hang).
MAX_POINTS = 100_000
#: Largest magnitude of LO and HI for an integer scenario key (``sim.seed``, ``sim.steps``):
#: 2**53, the last integer a float holds exactly, well inside the table's 64-bit integers.
MAX_INTEGER_PARAM = 2**53
#: Largest sweep cache entry read by ``--resume``, in bytes (a real entry is under 10 KB).
MAX_CACHE_ENTRY_BYTES = 1_000_000
#: Largest ``sweep.json`` or paving file ``where`` and ``verify --where`` read, in bytes.
MAX_WHERE_FILE_BYTES = 64_000_000
#: Seconds ``--scheduler`` waits for a Dask scheduler to accept and answer (name lookup,
#: connection and Dask's greeting together) before it gives up with a one-line error.
SCHEDULER_TIMEOUT_S = 10
