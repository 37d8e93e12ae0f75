"""Immutable run settings and the named profiles ``quick``, ``ci`` and ``deep``.

A profile fixes every budget that decides how hard a NOT_REFUTED search looked and how long a
claim may run, so a verdict can always say what it was computed with.  The same profiles are
registered with Hypothesis; ``ci`` is derandomised so CI runs are reproducible.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from apfcheck.errors import InvalidArgument

__all__ = ["PROFILES", "Settings", "get_profile", "register_hypothesis_profiles"]


@dataclass(frozen=True)
class Settings:
    """Budgets for one audit run.

    Parameters
    ----------
    profile
        Name of the profile these settings came from.
    seed
        Seed for every random draw a claim makes (sampling, multistarts).
    claim_timeout_s
        Safety time limit of one claim on one scenario, in wall-clock seconds.  It is not a
        budget: every verdict is bounded by work (boxes, samples, steps, re-runs), and this
        limit sits at least ten times above what the profile needs on a slow machine.  When it
        fires the result says "stopped by the safety time limit (machine too slow or
        overloaded)", is counted apart from budget-exhausted INCONCLUSIVE results, and
        ``verify`` exits 3.
    search_samples
        Number of random states a sampling search draws before it settles on NOT_REFUTED.
    hypothesis_max_examples
        ``max_examples`` of the matching Hypothesis profile.
    derandomize
        Whether Hypothesis runs derandomised (always true for ``ci``).
    sensitivity_runs
        Largest number of re-runs the assumption sensitivity pass makes (0 turns it off); a
        count, not a time, so which results get assessed does not depend on the machine.
    sensitivity_run_limit_s
        Safety time limit of one re-run (the claim's own limit applies when lower); as
        ``claim_timeout_s``, never a budget.
    sensitivity_max_s
        Safety time limit of the whole pass; re-runs past it are recorded as not assessed,
        stopped by the safety time limit, and ``verify`` exits 3.
    Examples
    --------
    >>> s = get_profile("ci")
    >>> s.derandomize
    True
    >>> s.replace(seed=7).seed
    7
    """

    profile: str
    seed: int = 20240917
    claim_timeout_s: float = 1200.0
    search_samples: int = 2000
    hypothesis_max_examples: int = 50
    derandomize: bool = False
    sensitivity_runs: int = 400
    sensitivity_run_limit_s: float = 1200.0
    sensitivity_max_s: float = 18000.0

    def __post_init__(self) -> None:
        if (isinstance(self.sensitivity_runs, bool) or not isinstance(self.sensitivity_runs, int)
                or self.sensitivity_runs < 0):
            raise InvalidArgument(f"sensitivity_runs must be an int >= 0, got "
                                  f"sensitivity_runs={self.sensitivity_runs!r}")
        if not self.sensitivity_max_s > 0:
            raise InvalidArgument(f"sensitivity_max_s must be positive, got "
                                  f"sensitivity_max_s={self.sensitivity_max_s!r}")
        if not self.sensitivity_run_limit_s > 0:
            raise InvalidArgument(f"sensitivity_run_limit_s must be positive, got "
                                  f"sensitivity_run_limit_s={self.sensitivity_run_limit_s!r}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise InvalidArgument(f"seed must be a non-negative int, got seed={self.seed!r}")
        if not self.claim_timeout_s > 0:
            raise InvalidArgument(
                f"claim_timeout_s must be positive, got claim_timeout_s={self.claim_timeout_s!r}"
            )
        if self.search_samples < 1:
            raise InvalidArgument(
                f"search_samples must be >= 1, got search_samples={self.search_samples!r}"
            )

    def replace(self, **changes: object) -> Settings:
        """Return a copy with ``changes`` applied (the original is frozen)."""
        return dataclasses.replace(self, **changes)


#: The time limits are safety nets only (see :class:`Settings`): at least ten times what each
#: profile needs on a slow machine.  Measured on 2 idle cores, the slowest quick-profile claim
#: run takes about 20 s and the whole quick audit of both presets about 5 min.
PROFILES: dict[str, Settings] = {
    "quick": Settings("quick", claim_timeout_s=600.0, search_samples=2000,
                      hypothesis_max_examples=30, sensitivity_runs=400,
                      sensitivity_run_limit_s=600.0, sensitivity_max_s=9000.0),
    "ci": Settings("ci", claim_timeout_s=1200.0, search_samples=5000,
                   hypothesis_max_examples=60, derandomize=True, sensitivity_runs=400,
                   sensitivity_run_limit_s=1200.0, sensitivity_max_s=18000.0),
    "deep": Settings("deep", claim_timeout_s=18000.0, search_samples=200000,
                     hypothesis_max_examples=1000, sensitivity_runs=5000,
                     sensitivity_run_limit_s=18000.0, sensitivity_max_s=864000.0),
}


def get_profile(name: str) -> Settings:
    """Return the named profile.

    Raises
    ------
    InvalidArgument
        If ``name`` is not one of ``quick``, ``ci`` or ``deep``.
    """
    try:
        return PROFILES[name]
    except KeyError:
        raise InvalidArgument(
            f"profile must be one of {', '.join(PROFILES)}, got profile={name!r}"
        ) from None


def register_hypothesis_profiles() -> None:
    """Register the three profiles with Hypothesis under the same names.

    ``ci`` is derandomised and has no deadline, so CI output is reproducible and independent of
    machine load.
    """
    from hypothesis import HealthCheck
    from hypothesis import settings as hsettings

    for name, s in PROFILES.items():
        hsettings.register_profile(
            name,
            max_examples=s.hypothesis_max_examples,
            derandomize=s.derandomize,
            deadline=None,
            suppress_health_check=[HealthCheck.too_slow],
            print_blob=not s.derandomize,
        )
