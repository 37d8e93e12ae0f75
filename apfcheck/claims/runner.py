"""Running collected claims: time limits, error capture, witness re-validation, results.

This module owns the turn from "a claim function" into "a recorded result": a crash becomes
ERROR (never REFUTED), a timeout or solver failure becomes INCONCLUSIVE, and a REFUTED verdict
only stands once its witness passed an independent re-check.  It also owns the report.json
form of a run (:meth:`AuditResult.to_json_dict`) and its exit code.  It must not render
reports or parse command lines.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import importlib.metadata
import platform
import re
import threading
import time
import traceback
import types
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import KW_ONLY, dataclass, field
from pathlib import Path
from typing import Any, Literal

import apfcheck
from apfcheck.claims import robustness as _robustness
from apfcheck.claims.collect import CollectedClaim
from apfcheck.claims.parallel import AuditPool, run_tasks
from apfcheck.claims.robustness import Robustness
from apfcheck.claims.spec import ClaimContext, ClaimSpec
from apfcheck.claims.verdict import PremiseFails, Status, Verdict
from apfcheck.claims.witness import (
    RecheckResult,
    Witness,
    get_rechecker,
    recheck_witness,
    to_jsonable,
)
from apfcheck.errors import (
    ClaimTimeout,
    ExitCode,
    InvalidArgument,
    SolverFailure,
    safety_stop_reason,
)
from apfcheck.settings import Settings
from apfcheck.timelimit import alarm

__all__ = [
    "CHOICES_KEY",
    "FAIL_ON",
    "TIMING_KEY",
    "TRACKED_LIBRARIES",
    "AuditResult",
    "ClaimOutcome",
    "ClaimResult",
    "CorrectedResult",
    "NotApplicable",
    "ProgressCallback",
    "library_versions",
    "run_claims",
]

#: ``evidence["stopped_by"]`` of a result cut off by a safety time limit.  Such a result is
#: no verdict (every budget that decides one is counted in work), so ``exit_code`` gives 3.
SAFETY_STOP = "safety-time-limit"


#: Accepted values of ``fail_on``.
FAIL_ON = ("refuted", "inconclusive", "never")

#: Verdict statuses of a re-run (the others are "not-assessed").
_VERDICT_VALUES = frozenset({"PROVED", "REFUTED", "NOT_REFUTED"})

#: Libraries whose versions every report records, because verdicts depend on them.
TRACKED_LIBRARIES = (
    "numpy", "sympy", "scipy", "casadi", "cvxpy", "clarabel", "codac", "hypothesis",
)

#: Number of innermost traceback frames an ERROR result keeps.
_TRACEBACK_FRAMES = 6

#: ``progress(done, total, label)``: called before each (claim, scenario) run, then before each
#: re-run of the sensitivity pass (with that pass's own total, labels ``sensitivity ...``), and
#: once at the end with ``done == total``.
ProgressCallback = Callable[[int, int, str], None]


@dataclass(frozen=True)
class CorrectedResult:
    """The recorded verdict of a corrected statement (see :class:`~apfcheck.claims.Corrected`).

    Parameters
    ----------
    statement
        The corrected statement.
    status, message, witness, evidence, revalidation
        As in :class:`ClaimResult`.
    """

    statement: str
    status: Status
    message: str
    _: KW_ONLY
    witness: Witness | None = None
    evidence: Mapping[str, Any] = field(default_factory=dict)
    revalidation: RecheckResult | None = None

    def to_json_dict(self) -> dict[str, Any]:
        """Return the report.json form of this corrected statement."""
        return {
            "statement": self.statement,
            "status": self.status.value,
            "message": self.message,
            "witness": None if self.witness is None else self.witness.to_json_dict(),
            "evidence": to_jsonable(self.evidence),
            "revalidation": _revalidation_json(self.revalidation),
        }


@dataclass(frozen=True)
class ClaimResult:
    """The recorded verdict of one claim on one scenario.

    Parameters
    ----------
    scenario
        Name of the scenario.
    status
        Final status, after witness re-validation (a REFUTED whose witness fails becomes ERROR).
    message
        The claim's message, or the runner's when it overrode the status.
    witness
        The witness, kept even when it failed re-validation so the report can show it.
    evidence
        The claim's evidence, plus the runner's (``exception``, ``traceback``, ``reason``...),
        without measured times: those move to ``timings``.
    timings
        Every time measured for this result, in seconds, and nothing else: ``total_s`` (the
        claim and its re-checks, wall clock) and each measured time the claim put in its
        evidence, under its dotted evidence path (see :data:`TIMING_KEY`).  Empty when the
        run was recorded without timings (:meth:`AuditResult.without_timings`).
    revalidation
        The re-check of a REFUTED witness; None when there was nothing to re-check.
    corrected
        The corrected statement's result, if the claim gave one.
    robustness
        How the verdict depends on the readings of the assumptions the check reads (see
        :mod:`apfcheck.claims.robustness`); None until the runner has assessed it.
    """

    scenario: str
    status: Status
    message: str
    _: KW_ONLY
    witness: Witness | None = None
    evidence: Mapping[str, Any] = field(default_factory=dict)
    timings: Mapping[str, float] = field(default_factory=dict)
    revalidation: RecheckResult | None = None
    corrected: CorrectedResult | None = None
    robustness: Robustness | None = None

    @property
    def duration_s(self) -> float | None:
        """Wall-clock time of the claim and its re-checks, or None if not recorded."""
        return self.timings.get("total_s")

    def to_json_dict(self) -> dict[str, Any]:
        """Return the report.json form of this result.

        The ``timings`` block is present only when timings were recorded, so a run without
        them is byte-reproducible.
        """
        out = {
            "scenario": self.scenario,
            "status": self.status.value,
            "message": self.message,
            "witness": None if self.witness is None else self.witness.to_json_dict(),
            "evidence": to_jsonable(self.evidence),
            "revalidation": _revalidation_json(self.revalidation),
            "corrected": None if self.corrected is None else self.corrected.to_json_dict(),
            "robustness": (self.robustness or _robustness.not_assessed(
                "not assessed by this run")).to_json_dict(),
        }
        if self.timings:
            out["timings"] = {k: round(float(v), 6) for k, v in self.timings.items()}
        return out


@dataclass(frozen=True)
class NotApplicable:
    """A scenario a claim does not apply to: its content lacks something the claim needs (the
    claim was not run), or the claim ran and returned
    :class:`~apfcheck.claims.PremiseFails` (a premise of the statement is false there).

    Parameters
    ----------
    scenario
        Name of the scenario.
    reason
        The missing needs in words, e.g. ``"needs fires: the scenario has none"`` (several are
        joined with ``"; "``), or ``"premise fails: <premise>: <why>"``.
    missing
        The missing ``needs`` tokens, e.g. ``("fires",)``; empty for a failed premise.
    premise
        The premise that fails, or None when a need is missing.
    evidence
        The facts behind a failed premise (empty for a missing need).

    Examples
    --------
    >>> NotApplicable("forest", "needs fires: the scenario has none", ("fires",)).to_json_dict()
    {'scenario': 'forest', 'reason': 'needs fires: the scenario has none', 'missing': ['fires']}
    >>> NotApplicable("code", "premise fails: robots repel: no", premise="robots repel",
    ...               evidence={"robots_repel": False}).to_json_dict()["premise"]
    'robots repel'
    """

    scenario: str
    reason: str
    missing: tuple[str, ...] = ()
    _: KW_ONLY
    premise: str | None = None
    evidence: Mapping[str, Any] = field(default_factory=dict)

    def to_json_dict(self) -> dict[str, Any]:
        """Return the report.json form of this record (``premise`` and ``evidence`` only for
        a failed premise)."""
        out: dict[str, Any] = {"scenario": self.scenario, "reason": self.reason,
                               "missing": list(self.missing)}
        if self.premise is not None:
            out["premise"] = self.premise
            out["evidence"] = to_jsonable(self.evidence)
        return out


@dataclass(frozen=True)
class ClaimOutcome:
    """One claim and its results, one per scenario it applies to.

    Parameters
    ----------
    spec
        The claim's metadata.
    results
        In the order of the run's scenarios; empty if the claim applies to none of them.
    claims_path
        The claim file, when it is not built in (a reproduce command then needs ``--claims``).
    not_applicable
        One record per scenario of the run whose content does not meet ``spec.needs``, or on
        which the claim returned :class:`~apfcheck.claims.PremiseFails`.
    """

    spec: ClaimSpec
    results: tuple[ClaimResult, ...]
    _: KW_ONLY
    claims_path: str | None = None
    not_applicable: tuple[NotApplicable, ...] = ()

    def result_for(self, scenario: str) -> ClaimResult | None:
        """Return the result on ``scenario``, or None if the claim does not apply to it."""
        return next((r for r in self.results if r.scenario == scenario), None)

    def not_applicable_for(self, scenario: str) -> NotApplicable | None:
        """Return why the claim did not run on ``scenario``, or None if it ran (or the
        scenario is not part of the run)."""
        return next((n for n in self.not_applicable if n.scenario == scenario), None)


@dataclass(frozen=True)
class AuditResult:
    """Everything one audit run found; reports are rendered from this alone.

    Parameters
    ----------
    apfcheck_version
        Version of apfcheck that ran.
    profile, seed
        The settings profile and seed.
    scenarios
        Names of the scenarios, in run order.
    claims
        One outcome per collected claim.
    started_at
        Start time, ISO 8601 in UTC; None when the run was recorded without timings.
    versions
        Versions of the libraries verdicts depend on ("absent" if not installed).
    scenario_info
        Per scenario name: ``description``, ``assumptions``, ``toml`` (the scenario file,
        so a reader can re-check a witness without apfcheck; None if it could not be dumped),
        ``preset`` (the shipped preset it was loaded as, else None), ``file`` (the path it
        was read from, else None) and ``census`` (what fixes each scenario key, see
        :mod:`apfcheck.scenario.census`; None for a stand-in that is not a Scenario).
    complete
        False when the run stopped before every planned (claim, scenario) pair ran: the
        results are those that finished.
    incomplete_reason
        Why the run stopped (``interrupted``, an internal error...), or None when complete.
    sensitivity
        What the assumption sensitivity pass did: its run budget and per-run limit (from the
        profile), the re-runs planned, made and left out.

    Examples
    --------
    >>> audit = AuditResult("0.1.0", "quick", 1, ("paper",), (), "2024-01-01T00:00:00+00:00")
    >>> audit.exit_code("refuted")  # nothing ran
    <ExitCode.NO_CLAIMS: 5>
    """

    apfcheck_version: str
    profile: str
    seed: int
    scenarios: tuple[str, ...]
    claims: tuple[ClaimOutcome, ...]
    started_at: str | None
    _: KW_ONLY
    versions: Mapping[str, str] = field(default_factory=dict)
    scenario_info: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    complete: bool = True
    incomplete_reason: str | None = None
    sensitivity: Mapping[str, Any] = field(default_factory=dict)

    def without_timings(self) -> AuditResult:
        """Return a copy with no wall-clock data: no start time and no result timings.

        Everything else an audit records depends only on its inputs and seed, so the reports
        of the copy are byte-reproducible.

        Examples
        --------
        >>> audit = AuditResult("0.1.0", "quick", 1, ("paper",), (), "2024-01-01T00:00:00+00:00")
        >>> audit.without_timings().started_at is None
        True
        """
        return dataclasses.replace(
            self,
            started_at=None,
            claims=tuple(
                dataclasses.replace(
                    o, results=tuple(dataclasses.replace(r, timings={}) for r in o.results)
                )
                for o in self.claims
            ),
        )

    def results(self) -> Iterator[ClaimResult]:
        """Yield every result of every claim."""
        for outcome in self.claims:
            yield from outcome.results

    def summary(self) -> dict[str, int]:
        """Return the number of results per status (all five statuses, zeros included).

        Corrected statements are not counted; their statuses are in the results.
        """
        counts = {s.value: 0 for s in Status}
        for r in self.results():
            counts[r.status.value] += 1
        return counts

    def safety_stops(self) -> list[str]:
        """Every run a safety time limit stopped, as ``"claim @ scenario"`` (re-runs included).

        Such a run is no verdict: the limits that decide verdicts are counted in work, and the
        time limits are safety nets far above what a profile needs.

        Examples
        --------
        >>> AuditResult("0.1.0", "quick", 1, ("paper",), (), "").safety_stops()
        []
        """
        stops = [f"{o.spec.id} @ {r.scenario}" for o in self.claims for r in o.results
                 if r.evidence.get("stopped_by") == SAFETY_STOP]
        reruns = int((self.sensitivity or {}).get("reruns_safety_stopped", 0))
        if reruns:
            stops.append(f"{reruns} sensitivity re-run{'s' * (reruns != 1)}")
        return stops

    def paper_refutations(self) -> dict[str, Any]:
        """Count the refutations of ``kind="paper"`` claims, each claim once.

        A claim refuted on several scenarios is one refuted claim (the same algebra checked on
        two presets is one finding, not two).  Its robustness is the best any of its
        refutations has: ``robust`` when some scenario refutes it under every other reading,
        else ``reading-dependent`` when some reading changes a verdict, else
        ``not-assessed``.  ``by_scenario`` gives the same counts per scenario, ``results`` the
        REFUTED results by their own robustness, and ``reruns`` the re-runs of the sensitivity
        pass behind these refutations: ``total``, ``not_assessed`` (every one without a
        verdict: an ERROR, an INCONCLUSIVE, a budget or time cap, whatever the result's own
        robustness) and, of those, ``error``.

        Examples
        --------
        >>> AuditResult("0.1.0", "quick", 1, ("paper",), (), "").paper_refutations()["claims"]
        0
        """
        rank = {status: i for i, status in enumerate(_robustness.ROBUSTNESS_STATUSES)}
        results = dict.fromkeys(_robustness.ROBUSTNESS_STATUSES, 0)
        by_scenario = {name: dict.fromkeys(("claims", *_robustness.ROBUSTNESS_STATUSES), 0)
                       for name in self.scenarios}
        best: dict[str, str] = {}
        reruns = {"total": 0, "not_assessed": 0, "error": 0}
        for outcome in self.claims:
            if outcome.spec.kind != "paper":
                continue
            for r in outcome.results:
                if r.status is not Status.REFUTED:
                    continue
                status = r.robustness.status if r.robustness else "not-assessed"
                results[status] += 1
                row = by_scenario.setdefault(
                    r.scenario, dict.fromkeys(("claims", *_robustness.ROBUSTNESS_STATUSES), 0))
                row["claims"] += 1
                row[status] += 1
                old = best.get(outcome.spec.id)
                if old is None or rank[status] < rank[old]:
                    best[outcome.spec.id] = status
                for o in r.robustness.readings if r.robustness else ():
                    reruns["total"] += 1
                    if o.status not in _VERDICT_VALUES:
                        reruns["not_assessed"] += 1
                        reruns["error"] += o.note.startswith("ERROR")
        claims = dict.fromkeys(_robustness.ROBUSTNESS_STATUSES, 0)
        for status in best.values():
            claims[status] += 1
        return {"claims": len(best), **claims, "by_scenario": by_scenario, "results": results,
                "reruns": reruns}

    def exit_code(self, fail_on: Literal["refuted", "inconclusive", "never"]) -> ExitCode:
        """Return the documented exit code of this run.

        Precedence: 5 when no claim ran; then 3 when a safety time limit stopped a run (see
        :meth:`safety_stops`); then 0 under ``never``; otherwise 3 for any ERROR
        (including a corrected statement's, since an ERROR means the audit itself is broken),
        1 for any REFUTED, and 6 for any INCONCLUSIVE under ``inconclusive``.

        Parameters
        ----------
        fail_on
            ``"refuted"``, ``"inconclusive"`` (which also fails on REFUTED) or ``"never"``.

        Raises
        ------
        InvalidArgument
            If ``fail_on`` is not one of these.
        """
        if fail_on not in FAIL_ON:
            raise InvalidArgument(
                f"fail_on must be one of {', '.join(FAIL_ON)}, got fail_on={fail_on!r}"
            )
        results = list(self.results())
        if not results:
            return ExitCode.NO_CLAIMS
        if self.safety_stops():
            # A safety time limit fired: those results are no verdicts, whatever fail_on says.
            return ExitCode.ERROR
        if fail_on == "never":
            return ExitCode.OK
        statuses = {r.status for r in results}
        statuses_with_corrected = statuses | {
            r.corrected.status for r in results if r.corrected is not None
        }
        if Status.ERROR in statuses_with_corrected:
            return ExitCode.ERROR
        if Status.REFUTED in statuses:
            return ExitCode.REFUTED
        if fail_on == "inconclusive" and Status.INCONCLUSIVE in statuses:
            return ExitCode.INCONCLUSIVE
        return ExitCode.OK

    def to_json_dict(self) -> dict[str, Any]:
        """Return the report.json document (docs/json.md).

        Examples
        --------
        >>> audit = AuditResult("0.1.0", "quick", 1, ("paper",), (), "2024-01-01T00:00:00+00:00")
        >>> list(audit.to_json_dict())  # doctest: +NORMALIZE_WHITESPACE
        ['apfcheck_version', 'profile', 'seed', 'started_at', 'complete', 'incomplete_reason',
         'scenarios', 'versions', 'summary', 'paper_refutations', 'sensitivity', 'scenario_info',
         'claims']
        """
        return {
            "apfcheck_version": self.apfcheck_version,
            "profile": self.profile,
            "seed": self.seed,
            "started_at": self.started_at,
            "complete": self.complete,
            "incomplete_reason": self.incomplete_reason,
            "scenarios": list(self.scenarios),
            "versions": to_jsonable(self.versions),
            "summary": self.summary(),
            "paper_refutations": self.paper_refutations(),
            "sensitivity": to_jsonable(self.sensitivity),
            "scenario_info": to_jsonable(self.scenario_info),
            "claims": [
                {
                    "id": o.spec.id,
                    "kind": o.spec.kind,
                    "source": o.spec.source,
                    "statement": o.spec.statement,
                    "results": [r.to_json_dict() for r in o.results],
                    "not_applicable": [n.to_json_dict() for n in o.not_applicable],
                }
                for o in self.claims
            ],
        }


def library_versions() -> dict[str, str]:
    """Return the installed versions of :data:`TRACKED_LIBRARIES` and Python.

    Examples
    --------
    >>> library_versions()["python"] == platform.python_version()
    True
    """
    versions = {"python": platform.python_version()}
    for name in TRACKED_LIBRARIES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = "absent"
    return versions


def _check_run_arguments(claims: list, scenarios, settings, progress, workers,
                         scheduler) -> None:
    """Raise InvalidArgument naming the first argument of :func:`run_claims` that is wrong."""
    seen_ids: set[str] = set()
    for c in claims:
        if not isinstance(c, CollectedClaim):
            raise InvalidArgument(f"claims must hold CollectedClaim, got {c!r}")
        if c.spec.id in seen_ids:
            raise InvalidArgument(f"claims: the id {c.spec.id!r} appears twice")
        seen_ids.add(c.spec.id)
    if not isinstance(scenarios, Mapping):
        raise InvalidArgument(f"scenarios must be a mapping, got scenarios={scenarios!r}")
    for key, scenario in scenarios.items():
        if getattr(scenario, "name", None) != key:
            raise InvalidArgument(
                f"scenarios: key {key!r} differs from the scenario's name "
                f"{getattr(scenario, 'name', None)!r}"
            )
    if not isinstance(settings, Settings):
        raise InvalidArgument(f"settings must be a Settings, got settings={settings!r}")
    if progress is not None and not callable(progress):
        raise InvalidArgument(f"progress must be callable or None, got progress={progress!r}")
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise InvalidArgument(f"workers must be a whole number >= 1, got workers={workers!r}")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise InvalidArgument(f"scheduler must be an address, got scheduler={scheduler!r}")


def _plan(claims: list[CollectedClaim], scenarios: Mapping[str, Any]
          ) -> tuple[list[tuple[CollectedClaim, str]], dict[int, list[NotApplicable]]]:
    """The (claim, scenario) runs to make, and per claim the scenarios that lack a need."""
    plan: list[tuple[CollectedClaim, str]] = []
    skipped: dict[int, list[NotApplicable]] = {id(c): [] for c in claims}
    for c in claims:
        for name, scenario in scenarios.items():
            unmet = c.spec.unmet_needs(scenario)
            if unmet:
                skipped[id(c)].append(NotApplicable(
                    name, "; ".join(reason for _, reason in unmet),
                    tuple(token for token, _ in unmet)))
            else:
                plan.append((c, name))
    return plan, skipped


_Answer = tuple["ClaimResult | NotApplicable", "frozenset[str] | None"]


def _main_task(scenarios: dict[str, Any], settings: Settings, sensitive: bool
               ) -> Callable[[tuple[CollectedClaim, str]], _Answer]:
    """What a worker does with one (claim, scenario) run of the main pass."""

    def one(task: tuple[CollectedClaim, str]) -> _Answer:
        collected, name = task
        # A mapping proxy does not pickle: each worker makes its own read-only view.
        view = types.MappingProxyType(scenarios)
        ctx = ClaimContext(scenario=view[name], settings=settings, scenarios=view)
        if sensitive:
            return _run_traced(collected, name, ctx, settings)
        return _run_one(collected, name, ctx, settings), None

    return one


class _MainPass:
    """The main pass's answers as they finish, put back in plan order by :meth:`collect`."""

    def __init__(self, plan: list[tuple[CollectedClaim, str]],
                 progress: ProgressCallback | None, results: dict[int, list[ClaimResult]],
                 skipped: dict[int, list[NotApplicable]],
                 reads: dict[tuple[str, str], frozenset[str]]) -> None:
        self.plan, self.progress = plan, progress
        self.results, self.skipped, self.reads = results, skipped, reads
        self.finished = 0
        self._done: dict[int, _Answer] = {}

    def on_done(self, i: int, answer: _Answer) -> None:
        self._done[i] = answer
        self.finished += 1
        total = len(self.plan)
        if self.progress is not None and self.finished < total:
            collected, name = self.plan[min(self.finished, total - 1)]
            self.progress(self.finished, total, f"{collected.spec.id} @ {name}")

    def collect(self) -> None:
        # In plan order, whichever finished first: the report does not depend on workers.
        for i, (collected, name) in enumerate(self.plan):
            if i not in self._done:
                continue
            result, keys = self._done.pop(i)
            if keys is not None:
                self.reads[(collected.spec.id, name)] = keys
            if isinstance(result, NotApplicable):
                self.skipped[id(collected)].append(result)
            else:
                self.results[id(collected)].append(result)


def _incomplete(audit: AuditResult, exc: BaseException, where: str, in_pass: bool
                ) -> AuditResult:
    """``audit`` marked incomplete: stopped by ``exc`` ``where`` (in the sensitivity pass?)."""
    why = "interrupted" if isinstance(exc, KeyboardInterrupt) else _describe(exc)
    return dataclasses.replace(
        audit, complete=False, incomplete_reason=f"{why} {where}"
        + (" (in the sensitivity pass, so no result has its robustness)" if in_pass else ""))


def run_claims(
    claims: Sequence[CollectedClaim],
    scenarios: Mapping[str, Any],
    settings: Settings,
    *,
    progress: ProgressCallback | None = None,
    workers: int = 1,
    scheduler: str | None = None,
) -> AuditResult:
    """Run every claim on every scenario whose content meets its ``needs``.

    A scenario that lacks a need gets a :class:`NotApplicable` record naming it instead of a
    result (scenario names decide nothing); so does one on which the claim returns
    :class:`~apfcheck.claims.PremiseFails` (the reason then starts ``premise fails:``).

    Each run has a safety time limit (the claim's ``timeout_s`` or
    ``settings.claim_timeout_s``), enforced with ``SIGALRM`` in the main thread and by a
    watchdog in any other (a Dask worker's).  The limit interrupts Python code only: a claim
    inside one long C call (a solver) is stopped when that call returns.

    Parameters
    ----------
    claims
        As returned by :func:`~apfcheck.claims.collect_claims`.
    scenarios
        Scenarios by name (each key must equal the scenario's ``name``), in run order.
    settings
        Budgets of the run.
    progress
        See :data:`ProgressCallback`.
    workers
        Number of processes the claim runs and the sensitivity re-runs are spread over
        (:mod:`apfcheck.claims.parallel`); the result is the same for any number.
    scheduler
        Address of a running Dask scheduler to run them on instead.

    Returns
    -------
    AuditResult

    Raises
    ------
    InvalidArgument
        If an argument has the wrong type or a scenario key differs from its name.
    KeyboardInterrupt, Exception
        When the run stops early (Ctrl-C, or an error outside any claim, which a claim's own
        error never is: it becomes ERROR).  The exception is re-raised with an attribute
        ``partial_audit``: the :class:`AuditResult` of the runs that finished, with
        ``complete=False`` and the reason.

    Examples
    --------
    >>> from pathlib import Path
    >>> from apfcheck.claims import CollectedClaim, Verdict, claim, get_claim_spec
    >>> from apfcheck.scenario import load_scenario
    >>> from apfcheck.settings import get_profile
    >>> @claim(id="demo.team", source="nowhere", statement="the team has 5 robots")
    ... def check_team(ctx):
    ...     n = ctx.scenario.robots.count
    ...     if n == 5:
    ...         return Verdict.proved("robots.count is 5")
    ...     return Verdict.inconclusive(f"robots.count is {n}", reason="not 5")
    >>> demo = CollectedClaim(get_claim_spec(check_team), check_team, Path("claim_demo.py"))
    >>> audit = run_claims([demo], {"paper": load_scenario("paper")}, get_profile("ci"))
    >>> audit.claims[0].results[0].status.value, audit.summary()["PROVED"]
    ('PROVED', 1)
    """
    claims = list(claims)
    _check_run_arguments(claims, scenarios, settings, progress, workers, scheduler)
    started_at = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    plan, skipped = _plan(claims, scenarios)
    total = len(plan)
    results: dict[int, list[ClaimResult]] = {id(c): [] for c in claims}
    sensitive = settings.sensitivity_runs > 0
    reads: dict[tuple[str, str], frozenset[str]] = {}
    sensitivity: dict[str, Any] = {"runs_budget": settings.sensitivity_runs,
                                   "run_limit_s": settings.sensitivity_run_limit_s,
                                   "max_s": settings.sensitivity_max_s}
    in_pass = False
    pool: AuditPool | None = None
    main = _MainPass(plan, progress, results, skipped, reads)

    try:
        pool = AuditPool(workers=workers, scheduler=scheduler)
        if progress is not None and plan:
            progress(0, total, f"{plan[0][0].spec.id} @ {plan[0][1]}")
        # The checks of one claim file on one scenario go to one worker: they share the file's
        # cached helpers (one filtered episode for two CBF claims, one basin analysis).
        run_tasks(plan, _main_task(dict(scenarios), settings, sensitive),
                  on_done=main.on_done, pool=pool,
                  group=lambda task: (task[1], str(task[0].path)))
        main.collect()
        shown = total
        if sensitive:
            in_pass = True
            sensitivity |= _assess(claims, scenarios, settings, results, reads, progress,
                                   pool)
            shown = max(total, sensitivity["reruns_planned"])
            in_pass = False
        else:
            off = _robustness.not_assessed(f"the sensitivity pass is off in profile "
                                           f"{settings.profile!r} (sensitivity_runs = 0)")
            for key, rs in results.items():
                results[key] = [dataclasses.replace(r, robustness=off) for r in rs]
        if progress is not None:
            progress(shown, shown, "done")
    except (KeyboardInterrupt, Exception) as exc:
        # The results that finished are still worth a report: hand them over with the
        # exception, marked incomplete, and let the caller decide what to write.
        main.collect()
        if pool is not None:
            pool.terminate()
        exc.partial_audit = _incomplete(  # type: ignore[union-attr]
            _audit(claims, scenarios, settings, results, skipped, started_at, sensitivity),
            exc, f"after {main.finished} of {total} claim runs", in_pass)
        raise
    finally:
        if pool is not None:
            pool.close()
    return _audit(claims, scenarios, settings, results, skipped, started_at, sensitivity)


def _audit(
    claims: Sequence[CollectedClaim],
    scenarios: Mapping[str, Any],
    settings: Settings,
    results: Mapping[int, Sequence[ClaimResult]],
    skipped: Mapping[int, Sequence[NotApplicable]],
    started_at: str,
    sensitivity: Mapping[str, Any],
) -> AuditResult:
    order = {name: k for k, name in enumerate(scenarios)}
    return AuditResult(
        apfcheck_version=apfcheck.__version__,
        profile=settings.profile,
        seed=settings.seed,
        scenarios=tuple(scenarios),
        claims=tuple(
            ClaimOutcome(
                spec=c.spec,
                results=tuple(results[id(c)]),
                claims_path=None if c.builtin else str(c.path),
                # Unmet needs are recorded before the run, failed premises during it: list
                # them in the run's scenario order either way.
                not_applicable=tuple(sorted(skipped[id(c)],
                                            key=lambda n: order.get(n.scenario, len(order)))),
            )
            for c in claims
        ),
        started_at=started_at,
        versions=library_versions(),
        scenario_info={name: _scenario_info(s) for name, s in scenarios.items()},
        sensitivity=sensitivity,
    )


def _run_traced(collected: CollectedClaim, scenario: str, ctx: ClaimContext,
                settings: Settings) -> tuple[ClaimResult | NotApplicable, frozenset[str]]:
    """:func:`_run_one`, also returning the scenario keys the check (and re-check) read."""
    from apfcheck.scenario.tracing import record_reads

    with record_reads() as keys:
        result = _run_one(collected, scenario, ctx, settings)
    return result, frozenset(keys)


def _assess(claims: Sequence[CollectedClaim], scenarios: Mapping[str, Any], settings: Settings,
            results: dict[int, list[ClaimResult]], reads: Mapping[tuple[str, str], frozenset],
            progress: ProgressCallback | None, pool: AuditPool | None = None
            ) -> dict[str, Any]:
    """The sensitivity pass: re-run touched checks under alternative readings, attach results."""
    by_id = {c.spec.id: c for c in claims}
    touches = {key: _robustness.touched_assumptions(scenarios[key[1]], keys)
               for key, keys in reads.items()}
    plans = _robustness.plan_sensitivity(scenarios, touches, [c.spec.id for c in claims])
    limit = settings.sensitivity_run_limit_s

    def run(claim_id: str, variant: Any, variants: Mapping[str, Any]
            ) -> tuple[str, str | None, str]:
        collected = by_id[claim_id]
        unmet = collected.spec.unmet_needs(variant)
        if unmet:
            return ("not-applicable", None, "under this reading the claim does not apply: "
                    + "; ".join(reason for _, reason in unmet))
        own = min(collected.spec.timeout_s or settings.claim_timeout_s, limit)
        rerun = dataclasses.replace(collected, spec=dataclasses.replace(collected.spec,
                                                                        timeout_s=own))
        ctx = ClaimContext(scenario=variant, settings=settings, scenarios=variants)
        r = _run_one(rerun, variant.name, ctx, settings)
        if isinstance(r, NotApplicable):
            return ("not-applicable", None, f"under this reading the claim does not apply: "
                    f"{r.reason}")
        if r.evidence.get("stopped_by") == SAFETY_STOP:
            # Not a verdict under this reading: the pass records it as not assessed.
            return (_robustness.SAFETY_STOPPED, None, r.message)
        return (r.status.value, None if r.corrected is None else r.corrected.status.value,
                r.message)

    outcomes, made = _robustness.run_plans(plans, scenarios, run=run,
                                           budget=settings.sensitivity_runs,
                                           max_seconds=settings.sensitivity_max_s,
                                           progress=progress,
                                           map_runs=lambda tasks, call, on_done: run_tasks(
                                               tasks, call, on_done=on_done, pool=pool,
                                               group=_same_variant))
    varied = {name for name, s in scenarios.items() if _robustness.has_readings(s)}
    for c in claims:
        results[id(c)] = [
            dataclasses.replace(r, robustness=dataclasses.replace(_robustness.judge(
                r.status.value, touches.get((c.spec.id, r.scenario), ()),
                outcomes.get((c.spec.id, r.scenario), ()), any_readings=r.scenario in varied),
                undeclared=_undeclared(scenarios[r.scenario], reads.get((c.spec.id, r.scenario),
                                                                        frozenset()), r)))
            for r in results[id(c)]]
    planned = sum(len(p.claim_ids) for p in plans)
    done = [o for rows in outcomes.values() for o in rows]
    failed = [o for o in done if o.status not in _VERDICT_VALUES]
    stopped = sum(1 for o in done if o.note.startswith(_robustness.SAFETY_STOPPED))
    return {"readings_tried": len(plans), "reruns_planned": planned, "reruns_made": made,
            "reruns_left_out": planned - made, "reruns_safety_stopped": stopped,
            "reruns_not_assessed": len(failed),
            "reruns_error": sum(o.note.startswith("ERROR") for o in failed)}


#: Evidence key under which a result names its claim-internal choices: ``{scenario key: what
#: the claim chose}``, for keys it reads but decides itself (the census then does not count
#: them as undeclared).
CHOICES_KEY = "choices"


def _same_variant(task: tuple[str, Any, Mapping[str, Any]]) -> int:
    # The re-runs under one reading share one variant object (and the caches keyed by it).
    return id(task[1])


def _undeclared(scenario: Any, keys: frozenset[str], result: ClaimResult) -> tuple[str, ...]:
    """The keys the check read that the census of ``scenario`` leaves uncovered and the
    result's evidence (and its corrected statement's) does not name as a choice."""
    from apfcheck.scenario.census import undeclared

    choices = set()
    for evidence in (result.evidence,
                     result.corrected.evidence if result.corrected is not None else {}):
        named = evidence.get(CHOICES_KEY) if isinstance(evidence, Mapping) else None
        if isinstance(named, Mapping):
            choices |= {str(k) for k in named}
    return undeclared(scenario, keys, choices)


def _run_one(
    collected: CollectedClaim, scenario: str, ctx: ClaimContext, settings: Settings
) -> ClaimResult | NotApplicable:
    """Run one claim on one scenario: its result, or a :class:`NotApplicable` record when the
    claim returned :class:`~apfcheck.claims.PremiseFails`."""
    limit = collected.spec.timeout_s or settings.claim_timeout_s
    runner_evidence: dict[str, Any] = {}
    start = time.perf_counter()
    try:
        with _time_limit(limit) as not_enforced:
            if not_enforced:
                runner_evidence["time_limit"] = f"{limit:g} s not enforced: {not_enforced}"
            verdict = collected.func(ctx)
            if isinstance(verdict, PremiseFails):
                # Not a verdict: the statement says nothing where its premise is false.
                return NotApplicable(scenario, verdict.describe(), premise=verdict.premise,
                                     evidence={**verdict.evidence, **runner_evidence})
            if not isinstance(verdict, Verdict):
                result = _error(
                    scenario,
                    f"claim returned {type(verdict).__name__}, expected a Verdict or "
                    "PremiseFails",
                    runner_evidence,
                )
            else:
                result = _recorded(scenario, verdict, runner_evidence)
    except ClaimTimeout:
        reason = safety_stop_reason(limit)
        result = ClaimResult(
            scenario, Status.INCONCLUSIVE, reason,
            evidence={**runner_evidence, "reason": reason, "stopped_by": SAFETY_STOP},
        )
    except SolverFailure as exc:
        result = ClaimResult(
            scenario,
            Status.INCONCLUSIVE,
            f"solver {exc.solver} failed: {exc.reason}",
            evidence={**runner_evidence, "reason": exc.reason, "solver": exc.solver},
        )
    except Exception as exc:
        result = _error(
            scenario,
            _describe(exc),
            {**runner_evidence, **_exception_evidence(exc)},
        )
    total_s = time.perf_counter() - start
    evidence, timings = _split_timings(result.evidence, "evidence.")
    corrected = result.corrected
    if corrected is not None:
        c_evidence, c_timings = _split_timings(corrected.evidence, "corrected.evidence.")
        corrected = dataclasses.replace(corrected, evidence=c_evidence)
        timings.update(c_timings)
    return dataclasses.replace(
        result, evidence=evidence, corrected=corrected, timings={"total_s": total_s, **timings}
    )


#: Evidence keys that hold a measured time, in seconds.  The runner moves them into the
#: result's ``timings`` so that everything else in a report depends only on inputs and seed.
#: (A simulated time is not one: name it otherwise, e.g. ``horizon``.)
TIMING_KEY = re.compile(r"seconds|duration_s|elapsed_s|elapsed_seconds|wall_s|wall_time_s|"
                        r"runtime_s")


def _split_timings(evidence: Mapping[str, Any], prefix: str) -> tuple[dict, dict[str, float]]:
    """Split ``evidence`` into (evidence without measured times, {dotted path: seconds}).

    Examples
    --------
    >>> _split_timings({"goals": [{"stats": {"boxes": 3, "seconds": 0.5}}]}, "evidence.")
    ({'goals': [{'stats': {'boxes': 3}}]}, {'evidence.goals.0.stats.seconds': 0.5})
    """
    timings: dict[str, float] = {}

    def strip(value: Any, path: str) -> Any:
        if isinstance(value, Mapping):
            kept = {}
            for key, item in value.items():
                if (isinstance(key, str) and TIMING_KEY.fullmatch(key)
                        and isinstance(item, int | float) and not isinstance(item, bool)):
                    timings[f"{path}{key}"] = float(item)
                else:
                    kept[key] = strip(item, f"{path}{key}.")
            return kept
        if isinstance(value, list | tuple):
            items = [strip(item, f"{path}{i}.") for i, item in enumerate(value)]
            return items if isinstance(value, list) else tuple(items)
        return value

    return strip(evidence, prefix), timings


def _recorded(scenario: str, verdict: Verdict, runner_evidence: dict[str, Any]) -> ClaimResult:
    """Turn a returned verdict into a result, re-checking REFUTED witnesses (time-limited)."""
    status, message, revalidation = _revalidated(verdict)
    corrected = None
    if verdict.corrected is not None:
        c_status, c_message, c_revalidation = _revalidated(verdict.corrected.verdict)
        corrected = CorrectedResult(
            statement=verdict.corrected.statement,
            status=c_status,
            message=c_message,
            witness=verdict.corrected.verdict.witness,
            evidence=verdict.corrected.verdict.evidence,
            revalidation=c_revalidation,
        )
    return ClaimResult(
        scenario=scenario,
        status=status,
        message=message,
        witness=verdict.witness,
        evidence={**verdict.evidence, **runner_evidence},
        revalidation=revalidation,
        corrected=corrected,
    )


def _revalidated(verdict: Verdict) -> tuple[Status, str, RecheckResult | None]:
    if verdict.status is not Status.REFUTED:
        return verdict.status, verdict.message, None
    witness = verdict.witness
    assert witness is not None  # Verdict guarantees a witness for REFUTED
    if witness.recheck is None and get_rechecker(witness.kind) is None:
        message = "REFUTED witness has no independent re-check"
        return Status.ERROR, message, RecheckResult(False, "none", message)
    try:
        check = recheck_witness(witness)
    except ClaimTimeout:
        # The re-check shares the claim's time limit; running out is INCONCLUSIVE, not ERROR.
        raise
    except Exception as exc:
        check = RecheckResult(False, "re-check raised", _describe(exc))
    if check.ok:
        return Status.REFUTED, verdict.message, check
    return Status.ERROR, f"witness failed re-validation: {check.detail or check.method}", check


def _error(scenario: str, message: str, evidence: Mapping[str, Any]) -> ClaimResult:
    return ClaimResult(scenario, Status.ERROR, message, evidence=dict(evidence))


def _describe(exc: BaseException) -> str:
    text = str(exc)
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _exception_evidence(exc: BaseException) -> dict[str, Any]:
    # The runner's own frames say nothing about the claim; keep the innermost claim frames.
    frames = [
        f for f in traceback.extract_tb(exc.__traceback__) if f.filename != __file__
    ][-_TRACEBACK_FRAMES:]
    return {
        "exception": type(exc).__name__,
        "traceback": [
            f"{Path(f.filename).name}:{f.lineno} in {f.name}: {(f.line or '').strip()}"
            for f in frames
        ],
    }


@contextlib.contextmanager
def _time_limit(seconds: float) -> Iterator[str | None]:
    """Raise ClaimTimeout in the block after ``seconds``.

    In the main thread ``SIGALRM`` raises it; in another thread (a Dask worker runs tasks in
    threads) a watchdog timer raises it asynchronously in the claim's thread.  Either way the
    exception arrives between two Python bytecodes, so a long C call finishes first.

    Yields None, or why the limit cannot be enforced (no ``setitimer`` on this platform).
    """
    if threading.current_thread() is not threading.main_thread():
        with _thread_watchdog(seconds):
            yield None
        return
    with alarm(seconds, lambda: ClaimTimeout(safety_stop_reason(seconds))) as enforced:
        yield None if enforced else "this platform has no signal.setitimer"


class _WatchdogTimeout(ClaimTimeout):
    """ClaimTimeout raised by the thread watchdog (an async exception takes no arguments)."""

    def __init__(self) -> None:
        super().__init__(_WatchdogTimeout.reason)

    reason = "stopped by the safety time limit"


@contextlib.contextmanager
def _thread_watchdog(seconds: float) -> Iterator[None]:
    import ctypes

    target = ctypes.c_ulong(threading.get_ident())
    state = {"armed": True, "fired": False}
    lock = threading.Lock()

    def fire() -> None:
        with lock:
            if state["armed"]:
                state["fired"] = True
                ctypes.pythonapi.PyThreadState_SetAsyncExc(target,
                                                           ctypes.py_object(_WatchdogTimeout))

    def disarm() -> bool:
        with lock:
            state["armed"] = False
        timer.cancel()
        if state["fired"]:
            # Clear an exception not delivered yet, so it cannot surface after the block.
            ctypes.pythonapi.PyThreadState_SetAsyncExc(target, None)
        return state["fired"]

    timer = threading.Timer(seconds, fire)
    timer.daemon = True
    timer.start()
    try:
        yield
    except BaseException:
        disarm()
        raise
    if disarm():  # the limit passed as the block ended: still a safety stop
        raise _WatchdogTimeout()


def _scenario_info(scenario: Any) -> dict[str, Any]:
    return {
        "description": scenario.description,
        "assumptions": [_assumption_info(a) for a in scenario.assumptions],
        "toml": _scenario_toml(scenario),
        # Identity from the loader, never from the name: a preset name, or the file it came from.
        "preset": scenario.preset,
        "file": scenario.source,
        "census": _census_info(scenario),
    }


def _census_info(scenario: Any) -> dict[str, Any] | None:
    from apfcheck.scenario import Scenario
    from apfcheck.scenario.census import census

    return census(scenario).to_json_dict() if isinstance(scenario, Scenario) else None


def _assumption_info(a: Any) -> dict[str, Any]:
    if isinstance(a, str):  # a scenario-like object from a caller, not a parsed Scenario
        return {"id": "", "text": a, "readings": [], "keys": []}
    return {"id": a.id, "text": a.text, "keys": list(a.keys),
            "readings": [{"name": r.name, "set": r.as_dict(),
                          **({"cites": r.cites} if r.cites else {})}
                         for r in a.readings]}


def _scenario_toml(scenario: Any) -> str | None:
    try:
        from apfcheck.scenario import Scenario, dumps_scenario
    except ImportError:
        return None
    if not isinstance(scenario, Scenario):
        return None
    return dumps_scenario(scenario)


def _revalidation_json(check: RecheckResult | None) -> dict[str, Any] | None:
    if check is None:
        return None
    return check.to_json_dict()
