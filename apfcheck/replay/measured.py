"""A violation as the independent replay of a trajectory witness measures it.

The simulation claims quote this measurement, not the finder's own number, and compare the two
(:meth:`Replayed.agrees_with`): where a closed loop amplifies rounding into a different
trajectory, the witness is chaotic.  This module only holds the record and the comparison; the
replays live in :mod:`apfcheck.replay.reference`.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["REPLAY_TOLERANCE", "Replayed"]

#: Finder and replay values agree when they differ by at most this, relative to
#: ``max(1, |finder value|)`` (in the quantity's own units); steps must agree exactly.
REPLAY_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Replayed:
    """A violation re-measured on the independent replay of a trajectory witness.

    Parameters
    ----------
    ok
        Whether the replay shows the violation.
    value
        What it measures there (a gap, a distance, a barrier value), or None when the
        violation has no size (a battery at 0, a missed deadline).
    step
        The trace step at which it measures it, or None when it found none.
    detail
        The re-check's words.

    Examples
    --------
    >>> rep = Replayed(True, -0.00136, 2076, "gap -0.00136 at step 2076")
    >>> rep.agrees_with(-0.01837, 2076), rep.agrees_with(-0.00136, 2076)
    (False, True)
    """

    ok: bool
    value: float | None
    step: int | None
    detail: str

    def agrees_with(self, finder_value: float | None, finder_step: int | None, *,
                    tolerance: float = REPLAY_TOLERANCE) -> bool:
        """Whether the finder's value and step are this replay's, within ``tolerance``
        (a value or step that either side lacks is not compared)."""
        if finder_step is not None and self.step is not None and int(finder_step) != self.step:
            return False
        if finder_value is None or self.value is None:
            return True
        return abs(self.value - finder_value) <= tolerance * max(1.0, abs(finder_value))
