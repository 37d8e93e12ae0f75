"""The single exception hierarchy of apfcheck.

Every error apfcheck raises on purpose derives from :class:`ApfcheckError`, and each subclass
also derives from the builtin exception that matches it, so callers may catch either.
The CLI maps :class:`ApfcheckError` subclasses to exit codes; anything else is a bug.
"""

from __future__ import annotations

__all__ = [
    "ApfcheckError",
    "ClaimCollectionError",
    "ClaimTimeout",
    "InvalidArgument",
    "InvalidScenario",
    "InvalidTrace",
    "SolverFailure",
    "WitnessRejected",
]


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


class ClaimCollectionError(ApfcheckError, ValueError):
    """A claims file could not be imported, or two claims share one id."""


class ClaimTimeout(ApfcheckError, TimeoutError):
    """A claim ran past its time limit; the runner turns this into INCONCLUSIVE."""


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
