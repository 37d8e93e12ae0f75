"""The one wall-clock safety limit: ``SIGALRM`` in the main thread.

A safety limit bounds a hang, never decides a verdict (budgets that decide are counted in
work).  The claims runner and the figure data both use :func:`alarm`.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator

__all__ = ["alarm"]


@contextlib.contextmanager
def alarm(seconds: float, error: Callable[[], BaseException]) -> Iterator[bool]:
    """Raise ``error()`` inside the block once ``seconds`` of wall time have passed.

    Yields whether the limit is enforced: only in the main thread of a platform with
    ``signal.setitimer``; elsewhere the block runs unbounded and the caller decides what that
    means.  The exception arrives between two bytecodes, so a long C call finishes first.  The
    previous ``SIGALRM`` handler is restored afterwards.

    Examples
    --------
    >>> import time
    >>> try:
    ...     with alarm(0.01, TimeoutError) as enforced:
    ...         while True:
    ...             time.sleep(0.001)
    ... except TimeoutError:
    ...     print("stopped", enforced)
    stopped True
    """
    main = threading.current_thread() is threading.main_thread()
    if not hasattr(signal, "setitimer") or not main:
        yield False
        return

    def on_alarm(signum: int, frame: object) -> None:
        raise error()

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield True
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        # None means the old handler was not set from Python; the default is the safe stand-in.
        signal.signal(signal.SIGALRM, signal.SIG_DFL if previous is None else previous)
