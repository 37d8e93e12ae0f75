"""The single exception hierarchy of apfcheck.

Every error apfcheck raises on purpose derives from :class:`ApfcheckError`, and each subclass
also derives from the builtin exception that matches it, so callers may catch either.
The CLI maps :class:`ApfcheckError` subclasses to exit codes; anything else is a bug.
"""

from __future__ import annotations

import enum

__all__ = [
    "ApfcheckError",
    "ClaimCollectionError",
    "ClaimTimeout",
    "ExitCode",
    "InvalidArgument",
    "InvalidScenario",
    "InvalidTrace",
    "OutputError",
    "SafetyTimeLimit",
    "SolverFailure",
    "WitnessRejected",
    "safety_stop_reason",
]


class ExitCode(enum.IntEnum):
    """Every exit code of the ``apfcheck`` command, in one place.

    ``OK``, ``REFUTED``, ``ERROR``, ``NO_CLAIMS`` and ``INCONCLUSIVE`` follow from the verdicts
    (``verify --fail-on`` chooses which count); ``INTERRUPTED`` is Ctrl-C or SIGTERM; ``USAGE``
    is bad input (a scenario, an option, a file), always with one line naming it; ``ERROR`` is
    also an internal error or a safety time limit, when apfcheck could not reach a verdict.

    Examples
    --------
    >>> int(ExitCode.USAGE), ExitCode(3).name
    (4, 'ERROR')
    """

    OK = 0
    REFUTED = 1
    INTERRUPTED = 2
    ERROR = 3
    USAGE = 4
    NO_CLAIMS = 5
    INCONCLUSIVE = 6


class ApfcheckError(Exception):
    """Root of every error apfcheck raises deliberately."""


class InvalidScenario(ApfcheckError, ValueError):
    """A scenario file or mapping is malformed.

    The message is one line that names the TOML key and the offending value, e.g.
    ``robots.battery: expected 5 entries (robots.count), got 4``.

    Parameters
    ----------
    key
        Dotted TOML key of the offending field (``""`` for the document itself).
    message
        What is wrong with it, including the value that was received.
    """

    def __init__(self, key: str, message: str) -> None:
        self.key = key
        self.detail = message
        super().__init__(f"{key}: {message}" if key else message)


class InvalidTrace(ApfcheckError, ValueError):
    """A recorded trajectory (``apfcheck monitor --trace``) is malformed or does not fit the
    scenario.

    The message is one line that names the array, column or option at fault and what it got,
    e.g. ``poses: expected shape (states, 3, robots) (rows x, y, theta) or (states, 2, robots),
    got (10, 4, 5)``.

    Parameters
    ----------
    field
        The array, column or option at fault (``"trace"`` for the file itself).
    message
        What is wrong with it, including the value that was received.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.detail = message
        super().__init__(f"trace: {message}" if field == "trace" else f"trace {field}: {message}")


class InvalidArgument(ApfcheckError, TypeError):
    """A public function received an argument it cannot use."""


class OutputError(ApfcheckError, OSError):
    """An output could not be written: the disk is full, the quota spent, the device failed.

    The message is one line naming the option and the file, e.g. ``out: no space left on
    device writing 'report/report.html'; the report folder is left as it was``.  Like bad
    input it is the environment's fault, not apfcheck's: the CLI exits 4.

    Parameters
    ----------
    message
        The whole one-line message.
    errno
        The ``errno`` of the refused write (``errno.ENOSPC`` for a full disk), kept as the
        ``errno`` attribute.
    """

    def __new__(cls, message: str, *, errno: int | None = None) -> OutputError:
        return super().__new__(cls, message)  # OSError.__new__ takes no keywords

    def __init__(self, message: str, *, errno: int | None = None) -> None:
        super().__init__(message)
        # Set after construction, so that str() stays the message without "[Errno 28] ".
        self.errno = errno


class ClaimCollectionError(ApfcheckError, ValueError):
    """A claims file could not be imported, or two claims share one id."""


class ClaimTimeout(ApfcheckError, TimeoutError):
    """A claim ran past its safety time limit; the runner records it as no verdict."""


class SafetyTimeLimit(ApfcheckError, TimeoutError):
    """A safety time limit stopped work whose output must not depend on the machine's speed.

    Raised by report figures: rather than draw a figure that depends on the wall clock, the
    report is not written and ``verify`` exits 3 with the message.
    """


class SolverFailure(ApfcheckError, RuntimeError):
    """A numerical solver did not return a usable answer.

    Claims turn this into an INCONCLUSIVE verdict that carries ``reason``.
    """

    def __init__(self, solver: str, reason: str) -> None:
        self.solver = solver
        self.reason = reason
        super().__init__(f"{solver}: {reason}")


class WitnessRejected(ApfcheckError, AssertionError):
    """An independent re-check did not confirm a REFUTED verdict's witness."""


def safety_stop_reason(seconds: float) -> str:
    """The one line that work stopped by a safety time limit carries.

    Examples
    --------
    >>> safety_stop_reason(600)
    'stopped by the safety time limit of 600 s (machine too slow or overloaded)'
    """
    return f"stopped by the safety time limit of {seconds:g} s (machine too slow or overloaded)"
