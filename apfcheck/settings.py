"""Immutable run settings and the named profiles ``quick``, ``ci`` and ``deep``.

A profile fixes every budget that decides how hard a NOT_REFUTED search looked and how long a
claim may run, so a verdict can always say what it was computed with.  Every work budget that
can change a verdict is a field here (boxes of the certified enumerations, seeds swept, replay
windows, witness tries, flow horizons): the claims read them from the settings they are given,
never from module constants, and a verdict that runs out of one names the field and its value.
The same profiles are registered with Hypothesis; ``ci`` is derandomised so CI runs are
reproducible.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from apfcheck.errors import InvalidArgument

__all__ = ["PROFILES", "Settings", "get_profile", "register_hypothesis_profiles"]

#: The work budgets that are counts (validated as ints; ``replay_window`` may be 0).
_COUNTS = ("max_boxes", "max_undecided_boxes", "region_max_boxes", "lyapunov_max_boxes",
           "basin_flow_steps", "max_sweep_seeds", "witness_tries", "replay_window",
           "liveness_jitters")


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
    max_boxes
        Boxes the branch and prune of :func:`~apfcheck.equilibria.find_critical_points`
        examines for one goal before it stops and leaves the rest undecided.  200,000 is about
        20 times what the presets' hardest goal needs (``paper-code``'s fires near the trees).
    max_undecided_boxes
        Undecided boxes that enumeration collects before it gives up (an arc of zeros or a
        stubborn region yields them by the hundred; past 500 the enumeration is incomplete
        anyway, and the rest of the arena is not worth paving).
    arc_width
        Width below which a box on an arc of zeros of grad U (a continuum around a repelling
        goal, which no box can ever settle) is left undecided rather than split further.
    region_max_boxes
        Arena boxes ``apfcheck region`` paves for one parameter box and goal before that
        parameter box is left undecided (or split, above the depth limit).
    lyapunov_max_boxes
        Boxes the interval check of a declared Lyapunov function
        (:func:`~apfcheck.equilibria.lyapunov.check_lyapunov`) examines per candidate.
    basin_flow_steps
        Steps of the gradient flow from each basin start (the convergence claims) before a
        start that reached no critical point counts as not converged.
    saddle_check_horizon
        Flow time (units of q' = -grad U) over which a basin start that ended near a saddle is
        continued, to see whether it really rests on the saddle's stable manifold.
    max_sweep_seeds
        Most start seeds swept by the simulation claims on an unfiltered scenario (the sweep
        is ``search_samples // 200`` seeds, at least 4, at most this).
    witness_tries
        Violating episodes tried, worst first, for one whose violation the independent replay
        reproduces (each try is one reference replay).
    replay_window
        Steps either side of a witness step within which the independent replay must show the
        same violation (the closed loop at dt = 1 drifts by rounding; 50 steps is about one
        robot crossing of a tree's clearance at full speed).
    liveness_jitters
        Jittered re-runs of a CBF liveness rest point (the perturbation test that says
        whether a deadlock survives perturbation).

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
    max_boxes: int = 200_000
    max_undecided_boxes: int = 500
    arc_width: float = 0.01
    region_max_boxes: int = 20_000
    lyapunov_max_boxes: int = 20_000
    basin_flow_steps: int = 3000
    saddle_check_horizon: float = 400.0
    max_sweep_seeds: int = 24
    witness_tries: int = 3
    replay_window: int = 50
    liveness_jitters: int = 16

    def __post_init__(self) -> None:
        for name in _COUNTS:
            value = getattr(self, name)
            least = 0 if name == "replay_window" else 1
            if isinstance(value, bool) or not isinstance(value, int) or value < least:
                raise InvalidArgument(f"{name} must be an int >= {least}, got {name}={value!r}")
        for name in ("arc_width", "saddle_check_horizon"):
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, int | float)
                    or not 0 < value < math.inf):
                raise InvalidArgument(f"{name} must be a positive finite number, got "
                                      f"{name}={value!r}")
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
#:
#: The ``quick`` work budgets are the committed audit's (reports/paper/ is written with them).
#: ``ci`` keeps them, except the Lyapunov boxes, so CI checks what the committed audit
#: computed.  ``deep`` scales up only budgets where more work can only decide more: boxes
#: (more boxes settle more of the arena), seeds swept and witness tries (more episodes can
#: only find more violations, or more that replay); the widths, horizons and windows that
#: define what is checked stay the same in every profile.
PROFILES: dict[str, Settings] = {
    "quick": Settings("quick", claim_timeout_s=600.0, search_samples=2000,
                      hypothesis_max_examples=30, sensitivity_runs=400,
                      sensitivity_run_limit_s=600.0, sensitivity_max_s=9000.0,
                      lyapunov_max_boxes=8_000),
    "ci": Settings("ci", claim_timeout_s=1200.0, search_samples=5000,
                   hypothesis_max_examples=60, derandomize=True, sensitivity_runs=400,
                   sensitivity_run_limit_s=1200.0, sensitivity_max_s=18000.0,
                   lyapunov_max_boxes=20_000),
    "deep": Settings("deep", claim_timeout_s=18000.0, search_samples=200000,
                     hypothesis_max_examples=1000, sensitivity_runs=5000,
                     sensitivity_run_limit_s=18000.0, sensitivity_max_s=864000.0,
                     max_boxes=1_000_000, lyapunov_max_boxes=100_000, max_sweep_seeds=96,
                     witness_tries=10),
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
