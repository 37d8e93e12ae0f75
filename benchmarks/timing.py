"""Medians of repeated in-process runs, shared by the benchmark scripts.

The CPU time of this (single-threaded) process is what a loaded shared machine does not
inflate; the wall time is kept beside it.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Timed:
    """Median CPU and wall seconds of ``repeats`` runs, and the last run's output."""

    cpu: float
    wall: float
    out: Any


def medians(fn: Callable[[], Any], repeats: int) -> Timed:
    """Run ``fn`` ``repeats`` times; the median CPU and wall times and the last output.

    Examples
    --------
    >>> t = medians(lambda: sum(range(1000)), 3)
    >>> t.out, t.cpu >= 0, t.wall >= 0
    (499500, True, True)
    """
    cpu, wall, out = [], [], None
    for _ in range(repeats):
        w, c = time.perf_counter(), time.process_time()
        out = fn()
        cpu.append(time.process_time() - c)
        wall.append(time.perf_counter() - w)
    return Timed(statistics.median(cpu), statistics.median(wall), out)
