"""Progress of long commands on stderr: a rich bar on a terminal, plain periodic lines elsewhere.

Commands (``simulate``, ``falsify``, ``equilibria``) open a :func:`progress_reporter` and call
the function it yields as work advances.  On a terminal that drives a rich bar with an ETA; when
stderr is not a terminal (logs, CI, pipes) it prints one plain line at most every
``interval_s`` seconds, so a short run stays silent and a long one shows it is alive.  The
library never prints: it only calls the callbacks the commands hand it.

``APFCHECK_PROGRESS_INTERVAL`` (seconds, default 10) sets the plain-line interval; 0 prints
every update; ``APFCHECK_PROGRESS=0`` switches progress output off. An ETA beyond
:data:`ETA_HORIZON_S` (a day) is shown as ``unknown``.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from collections.abc import Callable, Iterator
from typing import TextIO

__all__ = ["ETA_HORIZON_S", "Update", "format_eta", "plain_interval", "progress_reporter"]

#: ``update(completed, total=None, info="")``: report work done so far (``total`` may change,
#: e.g. when shrinking starts), with a short free-text ``info`` (best margin, phase).
Update = Callable[..., None]

_DEFAULT_INTERVAL_S = 10.0
#: ETAs beyond this many seconds (a day) are shown as "unknown": they extrapolate a rate
#: measured on a sliver of the work (the first boxes of a paving settle almost no area), and a
#: number like 137,258,739 s only misleads.
ETA_HORIZON_S = 86_400.0


def plain_interval() -> float:
    """Seconds between plain progress lines, from ``APFCHECK_PROGRESS_INTERVAL``.

    Examples
    --------
    >>> import os
    >>> os.environ.pop("APFCHECK_PROGRESS_INTERVAL", None) and None
    >>> plain_interval()
    10.0
    """
    raw = os.environ.get("APFCHECK_PROGRESS_INTERVAL")
    if raw is None:
        return _DEFAULT_INTERVAL_S
    try:
        value = float(raw)
    except ValueError:
        return _DEFAULT_INTERVAL_S
    return value if math.isfinite(value) and value >= 0 else _DEFAULT_INTERVAL_S


def format_eta(seconds: float | None) -> str:
    """An ETA for display: whole seconds, or ``"unknown"`` when none is known or it is beyond
    :data:`ETA_HORIZON_S`.

    Examples
    --------
    >>> format_eta(42.4), format_eta(137_258_739.0), format_eta(None)
    ('42 s', 'unknown', 'unknown')
    """
    if seconds is None or not math.isfinite(seconds) or seconds > ETA_HORIZON_S:
        return "unknown"
    return f"{max(seconds, 0.0):.0f} s"


def _eta(done: float, total: float | None, elapsed: float) -> str:
    if not total or done <= 0 or done >= total:
        return ""
    return f", ETA {format_eta(elapsed * (total - done) / done)}"


@contextlib.contextmanager
def progress_reporter(description: str, total: float | None, *, unit: str = "",
                      stream: TextIO | None = None, tty: bool | None = None,
                      interval_s: float | None = None) -> Iterator[Update]:
    """Yield an ``update(completed, total=None, info="")`` function that shows progress.

    Parameters
    ----------
    description
        What is being done, e.g. ``"simulate paper-code"``.
    total
        Amount of work (steps, examples, boxes); None when unknown.
    unit
        Name of the unit shown after the counts (``"steps"``); a unit starting with ``%``
        shows the share done instead (``"% of the arena settled"``).
    stream
        Where to write; default ``sys.stderr``.
    tty
        Force the terminal (True) or plain (False) form; default: ``stream.isatty()``.
    interval_s
        Seconds between plain lines; default :func:`plain_interval`.

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> with progress_reporter("demo", 4, unit="steps", stream=out, tty=False,
    ...                        interval_s=0) as update:
    ...     update(2, info="half")
    >>> out.getvalue().splitlines()[0]  # doctest: +ELLIPSIS
    'apfcheck: demo: 2/4 steps (50%), ... s elapsed, ETA ... s; half'
    """
    stream = sys.stderr if stream is None else stream
    if os.environ.get("APFCHECK_PROGRESS") == "0":
        yield lambda *args, **kwargs: None
        return
    is_tty = tty if tty is not None else bool(getattr(stream, "isatty", lambda: False)())
    if is_tty:
        with _rich(description, total, unit, stream) as update:
            yield update
        return
    every = plain_interval() if interval_s is None else interval_s
    start = time.monotonic()
    state = {"last": start, "printed": False, "done": 0.0, "total": total, "info": ""}

    def line() -> str:
        done, tot = state["done"], state["total"]
        elapsed = time.monotonic() - start
        if unit.startswith("%"):
            # Work measured as a share already: "42% of the arena settled".
            count, pct = f"{100 * done / (tot or 100):.0f}", ""
        else:
            count = f"{done:g}/{tot:g}" if tot else f"{done:g}"
            pct = f" ({100 * done / tot:.0f}%)" if tot else ""
        info = f"; {state['info']}" if state["info"] else ""
        sep = "" if unit.startswith("%") else " "
        return (f"apfcheck: {description}: {count}{sep + unit if unit else ''}{pct}, "
                f"{elapsed:.0f} s elapsed{_eta(done, tot, elapsed)}{info}")

    def update(completed: float, total: float | None = None, info: str = "") -> None:
        state["done"] = completed
        if total is not None:
            state["total"] = total
        if info:
            state["info"] = info
        now = time.monotonic()
        if now - state["last"] >= every:
            state["last"] = now
            state["printed"] = True
            print(line(), file=stream, flush=True)

    yield update
    if state["printed"]:
        # A log that showed progress also shows where it ended.
        print(line().replace(", ETA", "; was ETA") + " (finished)", file=stream, flush=True)


@contextlib.contextmanager
def _rich(description: str, total: float | None, unit: str, stream: TextIO) -> Iterator[Update]:
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    from rich.text import Text

    class BoundedTimeRemaining(TimeRemainingColumn):
        # rich would print a horizon-busting estimate as e.g. "38127:25:39".
        def render(self, task):
            remaining = task.time_remaining
            if remaining is not None and remaining > ETA_HORIZON_S:
                return Text("unknown", style="progress.remaining")
            return super().render(task)

    columns = [TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
               TextColumn(unit), TimeElapsedColumn(), TextColumn("ETA"),
               BoundedTimeRemaining(), TextColumn("{task.fields[info]}")]
    # Only reached for a terminal (or when the caller says so): draw even on a proxy stream.
    console = Console(file=stream, force_terminal=True)
    with Progress(*columns, console=console, transient=True) as bar:
        task = bar.add_task(description, total=total, info="")

        def update(completed: float, total: float | None = None, info: str = "") -> None:
            kwargs = {"completed": completed, "info": info} if info else {"completed": completed}
            if total is not None:
                kwargs["total"] = total
            bar.update(task, **kwargs)

        yield update
