"""Verdicts a claim returns: the five statuses and the invariants each one carries.

This module owns what a verdict must state (a witness for REFUTED, a search budget for
NOT_REFUTED, a reason for INCONCLUSIVE), and :class:`PremiseFails`, what a claim returns
instead of a verdict when a premise of the claimed statement is false on the scenario.  It
does not re-check witnesses or time claims; the runner does that.
"""

from __future__ import annotations

import enum
import types
from collections.abc import Mapping
from dataclasses import KW_ONLY, dataclass, field
from typing import Any

from apfcheck.claims.evidence import plain
from apfcheck.claims.witness import Witness, to_jsonable
from apfcheck.errors import InvalidArgument

__all__ = ["Corrected", "PremiseFails", "Status", "Verdict"]


class Status(enum.StrEnum):
    """The five verdicts (README, docs/claims.md).

    Examples
    --------
    >>> Status.REFUTED == "REFUTED"
    True
    >>> [s.value for s in Status]
    ['PROVED', 'REFUTED', 'NOT_REFUTED', 'INCONCLUSIVE', 'ERROR']
    """

    #: A symbolic identity or a certified interval computation shows the claim holds.
    PROVED = "PROVED"
    #: A witness shows the claim fails, and an independent computation re-checks it.
    REFUTED = "REFUTED"
    #: A search found no counterexample; this is not a proof.
    NOT_REFUTED = "NOT_REFUTED"
    #: A solver failed or time ran out.
    INCONCLUSIVE = "INCONCLUSIVE"
    #: The check itself crashed: a bug in apfcheck or in a claim file.
    ERROR = "ERROR"


@dataclass(frozen=True)
class Verdict:
    """What a claim function returns for one scenario.

    Prefer the constructors :meth:`proved`, :meth:`refuted`, :meth:`not_refuted` and
    :meth:`inconclusive`, which name what each status needs.

    Parameters
    ----------
    status
        One of :class:`Status` (a status name such as ``"PROVED"`` is accepted too).
    message
        One sentence a reader of the report understands without the code.
    witness
        Required for REFUTED; optional otherwise (it is only re-checked for REFUTED).
    evidence
        JSON-able facts behind the verdict.  NOT_REFUTED needs ``evidence["search_budget"]``
        (a non-empty mapping saying how much was searched); INCONCLUSIVE needs
        ``evidence["reason"]``.  The mapping is copied and made read-only; the payloads of
        :mod:`apfcheck.claims.evidence` in it are replaced by their ``to_json_dict()``.
    corrected
        The strongest corrected statement apfcheck can support, with its own verdict.

    Raises
    ------
    InvalidArgument
        If a status lacks what it needs, or ``evidence`` is not JSON-able.

    Examples
    --------
    >>> v = Verdict.not_refuted("no collision in 2000 sampled starts", budget={"samples": 2000})
    >>> v.status, v.evidence["search_budget"]["samples"]
    (<Status.NOT_REFUTED: 'NOT_REFUTED'>, 2000)
    >>> Verdict("REFUTED", "goal is not the only minimum")
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: a REFUTED verdict needs a witness, got witness=None
    """

    status: Status
    message: str
    _: KW_ONLY
    witness: Witness | None = None
    evidence: Mapping[str, Any] = field(default_factory=dict)
    corrected: Corrected | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "evidence", plain(self.evidence))
        try:
            object.__setattr__(self, "status", Status(self.status))
        except ValueError:
            raise InvalidArgument(
                f"status must be one of {', '.join(Status)}, got status={self.status!r}"
            ) from None
        if not isinstance(self.message, str) or not self.message.strip():
            raise InvalidArgument(f"message must be a non-empty str, got message={self.message!r}")
        if self.witness is not None and not isinstance(self.witness, Witness):
            raise InvalidArgument(f"witness must be a Witness or None, got {self.witness!r}")
        if not isinstance(self.evidence, Mapping):
            raise InvalidArgument(f"evidence must be a mapping, got evidence={self.evidence!r}")
        if self.corrected is not None and not isinstance(self.corrected, Corrected):
            raise InvalidArgument(f"corrected must be a Corrected or None, got {self.corrected!r}")
        if self.status is Status.REFUTED and self.witness is None:
            raise InvalidArgument("a REFUTED verdict needs a witness, got witness=None")
        if self.status is Status.NOT_REFUTED:
            budget = self.evidence.get("search_budget")
            if not isinstance(budget, Mapping) or not budget:
                raise InvalidArgument(
                    "a NOT_REFUTED verdict needs evidence['search_budget'], a non-empty mapping "
                    f"saying how much was searched, got {budget!r}"
                )
        if self.status is Status.INCONCLUSIVE:
            reason = self.evidence.get("reason")
            if not isinstance(reason, str) or not reason.strip():
                raise InvalidArgument(
                    f"an INCONCLUSIVE verdict needs evidence['reason'], a str, got {reason!r}"
                )
        to_jsonable(self.evidence, where="evidence")
        object.__setattr__(self, "evidence", types.MappingProxyType(dict(self.evidence)))

    @classmethod
    def proved(cls, message: str, **kwargs: Any) -> Verdict:
        """Return a PROVED verdict; ``kwargs`` are ``witness``, ``evidence``, ``corrected``.

        Examples
        --------
        >>> Verdict.proved("eq. 5 is the gradient of eq. 2").status
        <Status.PROVED: 'PROVED'>
        """
        return cls(Status.PROVED, message, **kwargs)

    @classmethod
    def refuted(cls, message: str, witness: Witness, **kwargs: Any) -> Verdict:
        """Return a REFUTED verdict carrying ``witness``; the runner re-checks it."""
        return cls(Status.REFUTED, message, witness=witness, **kwargs)

    @classmethod
    def not_refuted(cls, message: str, budget: Mapping[str, Any], **kwargs: Any) -> Verdict:
        """Return a NOT_REFUTED verdict; ``budget`` becomes ``evidence["search_budget"]``.

        Parameters
        ----------
        message
            What was searched for and not found.
        budget
            How much was searched, e.g. ``{"samples": 2000, "seed": 1}``, or a payload such
            as :class:`~apfcheck.claims.evidence.EpisodeBudget`.
        **kwargs
            ``evidence`` (merged with the budget), ``witness``, ``corrected``.
        """
        evidence = {**kwargs.pop("evidence", {}), "search_budget": budget}
        return cls(Status.NOT_REFUTED, message, evidence=evidence, **kwargs)

    @classmethod
    def inconclusive(cls, message: str, reason: str, **kwargs: Any) -> Verdict:
        """Return an INCONCLUSIVE verdict; ``reason`` becomes ``evidence["reason"]``."""
        evidence = {**kwargs.pop("evidence", {}), "reason": reason}
        return cls(Status.INCONCLUSIVE, message, evidence=evidence, **kwargs)


@dataclass(frozen=True)
class Corrected:
    """A corrected statement that replaces a false one, with its own verdict.

    Parameters
    ----------
    statement
        The corrected statement, e.g. "converges to the critical set, and here are its basins".
    verdict
        Its verdict.  It may not carry a further correction.

    Examples
    --------
    >>> c = Corrected("E stays within [20, 100]", Verdict.proved("sawtooth bounds hold"))
    >>> c.verdict.status
    <Status.PROVED: 'PROVED'>
    """

    statement: str
    verdict: Verdict

    def __post_init__(self) -> None:
        if not isinstance(self.statement, str) or not self.statement.strip():
            raise InvalidArgument(
                f"statement must be a non-empty str, got statement={self.statement!r}"
            )
        if not isinstance(self.verdict, Verdict):
            raise InvalidArgument(f"verdict must be a Verdict, got verdict={self.verdict!r}")
        if self.verdict.corrected is not None:
            # One level keeps the report readable; a correction of a correction is a new claim.
            raise InvalidArgument("a corrected verdict cannot carry a further correction")


@dataclass(frozen=True)
class PremiseFails:
    """What a claim returns, instead of a :class:`Verdict`, when the scenario's content meets
    its ``needs`` but a premise of the claimed statement is false there.

    A theorem says nothing where its premise fails, so it is neither proved nor refuted on
    that scenario: the runner records it as not applicable, with ``"premise fails: <premise>:
    <reason>"`` as the reason, next to the records of unmet ``needs``.  Use it for premises
    only a computation can decide (a property of the potential, a configuration); use
    ``needs`` for what the scenario's content shows at a glance.

    Parameters
    ----------
    premise
        The premise, as the source states it, e.g. ``"robots repel each other (eq. 6)"``.
    reason
        Why it is false on this scenario, naming the scenario key or fact that decides it.
    evidence
        JSON-able facts behind the decision (copied and made read-only; payloads are taken
        as their ``to_json_dict()``, as in :class:`Verdict`).

    Raises
    ------
    InvalidArgument
        If ``premise`` or ``reason`` is empty, or ``evidence`` is not JSON-able.

    Examples
    --------
    >>> p = PremiseFails("robots repel each other (eq. 6)", "potential.robots_repel is false")
    >>> p.describe()
    'premise fails: robots repel each other (eq. 6): potential.robots_repel is false'
    >>> PremiseFails("", "x")
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: premise must be a non-empty str, got premise=''
    """

    premise: str
    reason: str
    _: KW_ONLY
    evidence: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "evidence", plain(self.evidence))
        for name in ("premise", "reason"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value.strip():
                raise InvalidArgument(f"{name} must be a non-empty str, got {name}={value!r}")
        if not isinstance(self.evidence, Mapping):
            raise InvalidArgument(f"evidence must be a mapping, got evidence={self.evidence!r}")
        to_jsonable(self.evidence, where="evidence")
        object.__setattr__(self, "evidence", types.MappingProxyType(dict(self.evidence)))

    def describe(self) -> str:
        """The not-applicable reason the runner records: ``premise fails: <premise>: <reason>``."""
        return f"premise fails: {self.premise}: {self.reason}"
