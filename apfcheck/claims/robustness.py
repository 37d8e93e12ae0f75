"""The assumption sensitivity pass: does a verdict survive the other readings of the assumptions
its check reads?

A scenario lists its assumptions (:class:`~apfcheck.scenario.Assumption`); where the source
leaves a choice open, each way of reading it is a :class:`~apfcheck.scenario.Reading`, a set of
scenario key overrides.  While the runner checks a claim it records which scenario keys the
check reads (:func:`apfcheck.scenario.tracing.record_reads`); an assumption is *touched* when
one of its readings sets a key the check read.  This module then re-runs the check under every
other reading of every touched assumption and compares verdicts:

- ``robust``: every re-run gave the same verdict (or the check touches no assumption that has
  other readings);
- ``reading-dependent``: some reading gave another verdict; those readings are listed;
- ``not-assessed``: a re-run could not be done or did not conclude (the run budget of the
  profile, a time limit, an error), and none of the others changed the verdict.  The reason is
  recorded.

A re-run goes through the runner's own path (time limit, witness re-check), so a REFUTED under a
reading is as checked as the main one.  Re-runs are grouped by reading so that claims sharing a
computation (one episode, one equilibrium analysis) share it there too, as in the main run.  The
budget is a number of re-runs (``Settings.sensitivity_runs``), so which results get assessed does
not depend on the machine.  This module must not render reports or parse command lines.
"""

from __future__ import annotations

import time
import types
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import KW_ONLY, dataclass
from typing import Any, Literal

from apfcheck.claims.parallel import run_tasks
from apfcheck.claims.verdict import Status

__all__ = [
    "ROBUSTNESS_STATUSES",
    "SAFETY_STOPPED",
    "ReadingOutcome",
    "Robustness",
    "SensitivityPlan",
    "assumption_keys",
    "has_readings",
    "judge",
    "not_assessed",
    "plan_sensitivity",
    "run_plans",
    "touched_assumptions",
]

ROBUSTNESS_STATUSES = ("robust", "reading-dependent", "not-assessed")

#: How the note of a re-run cut off by a safety time limit starts (no verdict was reached).
SAFETY_STOPPED = "stopped by the safety time limit"

#: Statuses that are verdicts about the claim; the others say the check did not conclude.
_VERDICTS = frozenset({Status.PROVED, Status.REFUTED, Status.NOT_REFUTED})


@dataclass(frozen=True)
class ReadingOutcome:
    """The verdict of one check under one alternative reading.

    Parameters
    ----------
    assumption, reading
        Ids of the assumption and of the reading applied.
    status
        The verdict under that reading (``"PROVED"``, ...), or ``"not-assessed"``.
    note
        Why it was not assessed, or the re-run's message when it did not conclude.
    corrected
        The verdict of the corrected statement under that reading, if the claim has one.
    """

    assumption: str
    reading: str
    status: str
    _: KW_ONLY
    note: str = ""
    corrected: str | None = None

    def to_json_dict(self) -> dict[str, Any]:
        """Return the report.json form: ``assumption``, ``reading``, ``status`` (+ extras)."""
        out: dict[str, Any] = {"assumption": self.assumption, "reading": self.reading,
                               "status": self.status}
        if self.corrected is not None:
            out["corrected"] = self.corrected
        if self.note:
            out["note"] = self.note
        return out


@dataclass(frozen=True)
class Robustness:
    """How a result depends on the readings of the assumptions its check reads.

    Parameters
    ----------
    status
        ``"robust"``, ``"reading-dependent"`` or ``"not-assessed"``.
    readings
        One outcome per alternative reading of each touched assumption.
    touched
        Ids of the assumptions (with other readings) whose keys the check read.
    reason
        One line: why not assessed, or what the status rests on.
    undeclared
        Scenario keys the check read that the scenario's census leaves uncovered (neither
        fixed by the text nor declared by an assumption) and that the result's evidence does
        not name as a claim-internal choice (see :mod:`apfcheck.scenario.census`).

    Examples
    --------
    >>> r = judge("REFUTED", ("idle-rule",),
    ...           [ReadingOutcome("idle-rule", "avoid", "NOT_REFUTED")])
    >>> r.status, [o.reading for o in r.changed]
    ('reading-dependent', ['avoid'])
    """

    status: Literal["robust", "reading-dependent", "not-assessed"]
    readings: tuple[ReadingOutcome, ...] = ()
    touched: tuple[str, ...] = ()
    reason: str = ""
    _: KW_ONLY
    baseline: str = ""
    undeclared: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.status not in ROBUSTNESS_STATUSES:
            raise ValueError(f"status must be one of {ROBUSTNESS_STATUSES}, got {self.status!r}")

    @property
    def failed(self) -> tuple[ReadingOutcome, ...]:
        """The re-runs that gave no verdict (an ERROR, an INCONCLUSIVE, a budget or time cap),
        whatever the status: a reading-dependent result may have some too."""
        return tuple(o for o in self.readings if o.status not in _VERDICT_NAMES)

    @property
    def changed(self) -> tuple[ReadingOutcome, ...]:
        """The readings under which the verdict is another one."""
        return tuple(o for o in self.readings
                     if o.status != self.baseline and o.status in _VERDICT_NAMES)

    def to_json_dict(self) -> dict[str, Any]:
        """Return the report.json form ``{status, readings, touched, reason, undeclared}``."""
        return {"status": self.status,
                "readings": [o.to_json_dict() for o in self.readings],
                "touched": list(self.touched), "reason": self.reason,
                "undeclared": list(self.undeclared)}


_VERDICT_NAMES = frozenset(s.value for s in _VERDICTS)


def not_assessed(reason: str) -> Robustness:
    """A :class:`Robustness` that records why no sensitivity was assessed.

    Examples
    --------
    >>> not_assessed("sensitivity pass disabled").status
    'not-assessed'
    """
    return Robustness("not-assessed", reason=reason)


def judge(baseline: str, touched: Sequence[str],
          outcomes: Iterable[ReadingOutcome], *, any_readings: bool = True) -> Robustness:
    """Decide the robustness of a result whose verdict is ``baseline`` from its re-runs.

    Parameters
    ----------
    baseline
        The verdict under the scenario's own readings (``"REFUTED"``, ...).
    touched
        The touched assumptions (for the record).
    outcomes
        One per alternative reading tried (or skipped).
    any_readings
        Whether the scenario lists any alternative reading at all (if not, a robust verdict
        says that there was nothing to vary).

    Examples
    --------
    >>> judge("PROVED", (), []).status
    'robust'
    >>> judge("PROVED", ("dt",), [ReadingOutcome("dt", "half", "PROVED")]).status
    'robust'
    >>> judge("PROVED", ("dt",), [ReadingOutcome("dt", "half", "not-assessed",
    ...                                          note="run budget used up")]).reason
    'not assessed under dt=half: run budget used up'
    """
    outcomes = tuple(outcomes)
    touched = tuple(touched)
    if baseline not in _VERDICT_NAMES:
        return Robustness("not-assessed", outcomes, touched,
                          f"the result itself is {baseline}, so there is no verdict to compare",
                          baseline=baseline)
    changed = [o for o in outcomes if o.status in _VERDICT_NAMES and o.status != baseline]
    if changed:
        listed = ", ".join(f"{o.assumption}={o.reading} gives {o.status}" for o in changed)
        return Robustness("reading-dependent", outcomes, touched, listed, baseline=baseline)
    missing = [o for o in outcomes if o.status not in _VERDICT_NAMES]
    if missing:
        first = missing[0]
        more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
        return Robustness("not-assessed", outcomes, touched,
                          f"not assessed under {first.assumption}={first.reading}: "
                          f"{first.note or first.status}{more}", baseline=baseline)
    if not touched:
        why = ("the check reads no scenario key that an assumption's other readings set"
               if any_readings else "the scenario lists no other reading of any of its "
               "assumptions, so there is nothing to vary")
        return Robustness("robust", outcomes, touched, why, baseline=baseline)
    return Robustness("robust", outcomes, touched,
                      f"same verdict under all {len(outcomes)} other readings of "
                      f"{', '.join(touched)}", baseline=baseline)


def assumption_keys(assumption: Any) -> frozenset[str]:
    """The scenario keys any reading of ``assumption`` sets.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> sorted(assumption_keys(load_scenario("paper").assumption("idle-rule")))
    ['sim.idle']
    """
    return frozenset(k for r in assumption.readings for k, _ in r.overrides)


def _matches(key: str, reads: frozenset[str]) -> bool:
    # "trees" set by a reading matches any read of the layout; a dotted key matches itself and
    # any read below or above it (a table replaced whole, or one field of it read).
    return any(r == key or r.startswith(key + ".") or key.startswith(r + ".") for r in reads)


def touched_assumptions(scenario: Any, reads: frozenset[str]) -> tuple[str, ...]:
    """Ids of the assumptions with other readings whose keys appear in ``reads``.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> touched_assumptions(load_scenario("paper"), frozenset({"sim.idle", "arena.bounds"}))
    ('idle-rule',)
    """
    from apfcheck.scenario import Scenario, alternative_readings

    if not isinstance(scenario, Scenario):  # a caller's stand-in has no readings to vary
        return ()
    out = []
    for a in scenario.assumptions:
        if not alternative_readings(scenario, a):
            continue
        if any(_matches(k, reads) for k in assumption_keys(a)):
            out.append(a.id)
    return tuple(out)


@dataclass(frozen=True)
class SensitivityPlan:
    """The re-runs of one scenario under one alternative reading.

    Parameters
    ----------
    scenario
        Name of the scenario.
    assumption, reading
        Ids of the assumption and of the alternative reading.
    variant
        The scenario with that reading applied, or None if it is not a valid scenario.
    claim_ids
        The claims (in run order) whose checks touch the assumption on that scenario.
    error
        Why the variant could not be built, when ``variant`` is None.
    """

    scenario: str
    assumption: str
    reading: str
    variant: Any
    claim_ids: tuple[str, ...]
    error: str = ""


def _assumptions(scenario: Any) -> tuple:
    from apfcheck.scenario import Scenario

    return scenario.assumptions if isinstance(scenario, Scenario) else ()


def has_readings(scenario: Any) -> bool:
    """Whether ``scenario`` lists any reading other than the one in force.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> has_readings(load_scenario("paper")), has_readings(load_scenario("paper-code"))
    (True, False)
    """
    from apfcheck.scenario import alternative_readings

    return any(alternative_readings(scenario, a) for a in _assumptions(scenario))


def plan_sensitivity(scenarios: Mapping[str, Any],
                     touches: Mapping[tuple[str, str], tuple[str, ...]],
                     claim_order: Sequence[str]) -> list[SensitivityPlan]:
    """Every (scenario, alternative reading) with the claims whose checks touch it.

    Parameters
    ----------
    scenarios
        Scenarios by name.
    touches
        ``(claim_id, scenario) -> touched assumption ids``, from the main run.
    claim_order
        Claim ids in run order.
    """
    from apfcheck.errors import InvalidScenario
    from apfcheck.scenario import alternative_readings, apply_reading

    plans = []
    for name, scenario in scenarios.items():
        for a in _assumptions(scenario):
            claim_ids = tuple(c for c in claim_order if a.id in touches.get((c, name), ()))
            if not claim_ids:
                continue
            for reading in alternative_readings(scenario, a):
                try:
                    variant, error = apply_reading(scenario, reading), ""
                except InvalidScenario as exc:
                    variant, error = None, f"the reading gives no valid scenario ({exc})"
                plans.append(SensitivityPlan(name, a.id, reading.name, variant, claim_ids,
                                             error))
    return plans


def run_plans(plans: Sequence[SensitivityPlan], scenarios: Mapping[str, Any], *,
              run: Callable[[str, Any, Mapping[str, Any]], tuple[str, str | None, str]],
              budget: int,
              max_seconds: float = float("inf"),
              progress: Callable[[int, int, str], None] | None = None,
              map_runs: Callable[..., list[Any]] | None = None,
              ) -> tuple[dict[tuple[str, str], list[ReadingOutcome]], int]:
    """Carry out ``plans`` within ``budget`` re-runs.

    Which re-runs are made is decided before any runs: the first ``budget`` re-runs in plan
    order that have a valid variant.  So the outcome does not depend on how the re-runs are
    spread over workers or in which order they finish.

    Parameters
    ----------
    plans
        From :func:`plan_sensitivity`.
    scenarios
        The run's scenarios by name (a variant replaces its scenario in the mapping a claim
        sees, so a claim comparing scenarios compares the variant).
    run
        ``run(claim_id, variant, scenarios) -> (status, corrected_status, message)``.
    budget
        Largest number of re-runs; the rest are recorded as not assessed.
    max_seconds
        A safety time limit on the whole pass, far above what a profile needs; a re-run that
        would start past it is recorded as not assessed with a note that starts with
        :data:`SAFETY_STOPPED` (``verify`` then exits 3: the audit is no verdict there).
    progress
        ``progress(done, total, label)``.
    map_runs
        ``map_runs(tasks, call, on_done) -> results``: how the re-runs are carried out, for
        example :func:`apfcheck.claims.parallel.run_tasks` on worker processes; by default
        that function in this process, one after the other.

    Returns
    -------
    tuple
        ``(claim_id, scenario) -> outcomes`` in plan order, and the number of re-runs made.
    """
    total = sum(len(p.claim_ids) for p in plans)
    slots: list[tuple[tuple[str, str], SensitivityPlan, ReadingOutcome | int]] = []
    tasks: list[tuple[str, Any, dict[str, Any]]] = []
    labels: list[str] = []
    for plan in plans:
        variants = {**scenarios, plan.scenario: plan.variant}
        for claim_id in plan.claim_ids:
            key = (claim_id, plan.scenario)
            if plan.variant is None:
                slots.append((key, plan, ReadingOutcome(plan.assumption, plan.reading,
                                                        "not-assessed", note=plan.error)))
            elif len(tasks) >= budget:
                slots.append((key, plan, ReadingOutcome(
                    plan.assumption, plan.reading, "not-assessed",
                    note=f"the profile's budget of {budget} re-runs was used up")))
            else:
                slots.append((key, plan, len(tasks)))
                tasks.append((claim_id, plan.variant, variants))
                labels.append(f"sensitivity {claim_id} @ {plan.scenario} "
                              f"[{plan.assumption}={plan.reading}]")
    # Wall-clock time on purpose, and only as a safety net: comparable across the machines
    # of a cluster, and never a budget.
    deadline = time.time() + max_seconds

    def one(task: tuple[str, Any, dict[str, Any]]) -> tuple[str, str | None, str] | None:
        if time.time() > deadline:
            return None
        claim_id, variant, variants = task
        return run(claim_id, variant, types.MappingProxyType(variants))

    finished = [total - len(tasks)]
    if progress is not None and labels:
        progress(finished[0], total, labels[0])

    def on_done(i: int, _: Any) -> None:
        finished[0] += 1
        if progress is not None:
            progress(finished[0], total, labels[i])

    if map_runs is None:
        answers = run_tasks(tasks, one, on_done=on_done)
    else:
        answers = map_runs(tasks, one, on_done)
    out: dict[tuple[str, str], list[ReadingOutcome]] = {}
    done = 0
    for key, plan, slot in slots:
        if isinstance(slot, ReadingOutcome):
            outcome = slot
        elif answers[slot] is None:
            outcome = ReadingOutcome(plan.assumption, plan.reading, "not-assessed",
                                     note=f"{SAFETY_STOPPED}: the pass's safety time limit "
                                          f"of {max_seconds:g} s was reached (machine too "
                                          "slow or overloaded)")
        else:
            status, corrected, message = answers[slot]
            done += 1
            if status in _VERDICT_NAMES:
                note = ""
            elif status == SAFETY_STOPPED:
                note = message  # already reads "stopped by the safety time limit of ..."
            else:
                note = f"{status}: {message}" if message else ""
            outcome = ReadingOutcome(plan.assumption, plan.reading,
                                     status if status in _VERDICT_NAMES else "not-assessed",
                                     note=note, corrected=corrected)
        out.setdefault(key, []).append(outcome)
    return out, done
