"""Witnesses of REFUTED verdicts, their independent re-checks, and JSON conversion.

This module owns what a witness must contain (the per-kind fields of the report.json contract
in docs/json.md), the registry of generic re-checkers, and :func:`to_jsonable`, the one helper
that turns claim output (numpy, SymPy, tuples, paths) into plain JSON values.  It must not run
claims or decide verdicts; the runner does that.
"""

from __future__ import annotations

import dataclasses
import enum
import fractions
import math
import types
from collections.abc import Callable, Mapping
from dataclasses import KW_ONLY, dataclass, field
from decimal import Decimal
from pathlib import PurePath
from typing import Any

from apfcheck.claims.evidence import plain
from apfcheck.errors import InvalidArgument, WitnessRejected

__all__ = [
    "WITNESS_KINDS",
    "RecheckResult",
    "Witness",
    "get_rechecker",
    "recheck_witness",
    "register_rechecker",
    "to_jsonable",
]

#: Required data fields of each witness kind.  The first four are the original report.json contract;
#: ``comparison`` carries a table of values that differ (e.g. paper vs paper-code).
WITNESS_KINDS: Mapping[str, tuple[str, ...]] = types.MappingProxyType({
    "critical_point": ("point", "goal", "type", "enclosure"),
    "state": ("variables",),
    "trajectory": ("scenario_toml", "step", "robots"),
    "expression": ("lhs", "rhs", "difference"),
    "comparison": ("rows",),
})


@dataclass(frozen=True)
class RecheckResult:
    """Outcome of re-checking a witness independently of the code that found it.

    Parameters
    ----------
    ok
        Whether the re-check confirms the witness.
    method
        How it was re-checked, e.g. ``"exact rational re-evaluation in SymPy"``.
    detail
        What the re-check computed (values, margins), or why it failed.
    shares_code_with_finder
        Whether the re-check runs any of the code that found the witness (the dynamics, the
        monitors).  ``False`` for an independent replay; ``True`` when only the measurement
        is independent; ``None`` when the re-check does not say.

    Examples
    --------
    >>> RecheckResult(True, "exact rational re-evaluation in SymPy", "grad U = (0, 0)").ok
    True
    >>> RecheckResult(True, "reference stepper", "", shares_code_with_finder=False).to_json_dict()
    {'ok': True, 'method': 'reference stepper', 'detail': '', 'shares_code_with_finder': False}
    """

    ok: bool
    method: str
    detail: str
    _: KW_ONLY
    shares_code_with_finder: bool | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.ok, bool):
            raise InvalidArgument(f"ok must be a bool, got ok={self.ok!r}")
        if not isinstance(self.method, str) or not self.method.strip():
            raise InvalidArgument(f"method must be a non-empty str, got method={self.method!r}")
        if not isinstance(self.detail, str):
            raise InvalidArgument(f"detail must be a str, got detail={self.detail!r}")
        if self.shares_code_with_finder is not None and not isinstance(
                self.shares_code_with_finder, bool):
            raise InvalidArgument("shares_code_with_finder must be a bool or None, got "
                                  f"shares_code_with_finder={self.shares_code_with_finder!r}")

    def to_json_dict(self) -> dict[str, Any]:
        """The report.json ``revalidation`` object (the sharing flag only when it is known)."""
        out: dict[str, Any] = {"ok": self.ok, "method": self.method, "detail": self.detail}
        if self.shares_code_with_finder is not None:
            out["shares_code_with_finder"] = self.shares_code_with_finder
        return out


@dataclass(frozen=True)
class Witness:
    """Evidence that a claim fails, re-checkable from the scenario file plus ``data``.

    Parameters
    ----------
    kind
        One of :data:`WITNESS_KINDS`: ``critical_point``, ``state``, ``trajectory``,
        ``expression`` or ``comparison``.
    data
        JSON-able fields; each kind requires the fields listed in :data:`WITNESS_KINDS` and may
        carry more.  ``kind`` itself is not allowed as a key, because report.json flattens the
        witness to ``{"kind": ..., **data}``.  The mapping is copied and made read-only.  A
        payload of :mod:`apfcheck.claims.evidence` (a
        :class:`~apfcheck.claims.evidence.TrajectoryWitness`) is taken as its
        ``to_json_dict()``.
    recheck
        Independent re-check of this witness, called by the runner as ``recheck(witness)``.
        It is excluded from equality, repr and JSON.

    Raises
    ------
    InvalidArgument
        If ``kind`` is unknown, a required field is missing, or ``data`` is not JSON-able.

    Examples
    --------
    >>> w = Witness("expression", {"lhs": "x**2", "rhs": "x", "difference": "x**2 - x"})
    >>> w.kind, sorted(w.data)
    ('expression', ['difference', 'lhs', 'rhs'])
    >>> Witness("state", {})
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: 'state' witness is missing variables (needs: variables)
    """

    kind: str
    data: Mapping[str, Any]
    _: KW_ONLY
    recheck: Callable[[Witness], RecheckResult] | None = field(
        default=None, compare=False, repr=False
    )

    def __post_init__(self) -> None:
        object.__setattr__(self, "data", plain(self.data))
        if self.kind not in WITNESS_KINDS:
            raise InvalidArgument(
                f"kind must be one of {', '.join(WITNESS_KINDS)}, got kind={self.kind!r}"
            )
        if not isinstance(self.data, Mapping):
            raise InvalidArgument(f"data must be a mapping, got data={self.data!r}")
        bad_keys = [k for k in self.data if not isinstance(k, str)]
        if bad_keys:
            raise InvalidArgument(f"data keys must be str, got {bad_keys[0]!r}")
        if "kind" in self.data:
            raise InvalidArgument("data must not contain 'kind'; it is the witness's own field")
        required = WITNESS_KINDS[self.kind]
        missing = [name for name in required if name not in self.data]
        if missing:
            raise InvalidArgument(
                f"{self.kind!r} witness is missing {', '.join(missing)} "
                f"(needs: {', '.join(required)})"
            )
        if self.recheck is not None and not callable(self.recheck):
            raise InvalidArgument(f"recheck must be callable or None, got {self.recheck!r}")
        # Fail here, inside the claim, rather than when the report is written at the end.
        to_jsonable(self.data, where="witness.data")
        object.__setattr__(self, "data", types.MappingProxyType(dict(self.data)))

    def to_json_dict(self) -> dict[str, Any]:
        """Return the report.json form ``{"kind": ..., **data}``.

        Examples
        --------
        >>> Witness("state", {"variables": {"x": (1, 2)}}).to_json_dict()
        {'kind': 'state', 'variables': {'x': [1, 2]}}
        """
        return {"kind": self.kind, **to_jsonable(self.data)}


_RECHECKERS: dict[str, Callable[[Witness], RecheckResult]] = {}


def register_rechecker(kind: str, fn: Callable[[Witness], RecheckResult]) -> None:
    """Register a generic re-checker for witnesses of ``kind`` that carry no ``recheck``.

    A generic re-checker must recompute the witness from its data alone, never by calling the
    code that produced it.  Registering a kind twice replaces the earlier re-checker.

    Parameters
    ----------
    kind
        One of :data:`WITNESS_KINDS`.
    fn
        Called as ``fn(witness)``; returns a :class:`RecheckResult`.

    Raises
    ------
    InvalidArgument
        If ``kind`` is unknown or ``fn`` is not callable.
    """
    if kind not in WITNESS_KINDS:
        raise InvalidArgument(f"kind must be one of {', '.join(WITNESS_KINDS)}, got kind={kind!r}")
    if not callable(fn):
        raise InvalidArgument(f"fn must be callable, got fn={fn!r}")
    _RECHECKERS[kind] = fn


def get_rechecker(kind: str) -> Callable[[Witness], RecheckResult] | None:
    """Return the generic re-checker registered for ``kind``, or None."""
    return _RECHECKERS.get(kind)


def recheck_witness(witness: Witness) -> RecheckResult:
    """Re-check ``witness`` with its own ``recheck`` or the generic one for its kind.

    No generic re-checker ships yet: parsing ``lhs``/``rhs`` strings back into SymPy would go
    through ``eval`` (never done on user strings), so claims supply ``recheck``.

    Raises
    ------
    WitnessRejected
        If there is no re-checker, or it returns something other than a RecheckResult.
    """
    if not isinstance(witness, Witness):
        raise InvalidArgument(f"witness must be a Witness, got {witness!r}")
    fn = witness.recheck or _RECHECKERS.get(witness.kind)
    if fn is None:
        raise WitnessRejected("REFUTED witness has no independent re-check")
    result = fn(witness)
    if not isinstance(result, RecheckResult):
        raise WitnessRejected(
            f"re-check returned {type(result).__name__}, expected a RecheckResult"
        )
    return result


def to_jsonable(value: Any, *, where: str = "value") -> Any:
    """Convert ``value`` to plain JSON types (dict, list, str, int, float, bool, None).

    Tuples and sets become lists, mappings become dicts with str keys, numpy scalars and
    arrays become Python numbers and nested lists, SymPy integers become int, SymPy floats
    become float, other SymPy objects (rationals, expressions) become their exact ``str``,
    paths and enums become strings, dataclasses become dicts of their fields.  Non-finite
    floats become the strings ``"nan"``, ``"inf"`` and ``"-inf"`` because JSON has no such
    numbers.

    Parameters
    ----------
    value
        The object to convert.
    where
        Dotted location used in the error message.

    Raises
    ------
    InvalidArgument
        If some part of ``value`` has no JSON form; the message names its location.

    Examples
    --------
    >>> import numpy as np
    >>> to_jsonable({"p": np.array([0.5, 1.0]), "n": np.int64(3), "t": (1, float("inf"))})
    {'p': [0.5, 1.0], 'n': 3, 't': [1, 'inf']}
    """
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, enum.Enum):
        return to_jsonable(value.value, where=where)
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return _float(value)
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v, where=f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v, where=f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, set | frozenset):
        items = [to_jsonable(v, where=f"{where}[]") for v in value]
        # Sets have no order; sort so the same run always writes the same report.
        return sorted(items, key=repr)
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, fractions.Fraction | Decimal):
        return str(value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {
            f.name: to_jsonable(getattr(value, f.name), where=f"{where}.{f.name}")
            for f in dataclasses.fields(value)
            if f.repr
        }
    module = type(value).__module__ or ""
    if module.startswith("numpy"):
        return _numpy(value, where)
    if module.startswith("sympy"):
        return _sympy(value)
    raise InvalidArgument(
        f"{where}: cannot convert {type(value).__name__} to JSON, got {value!r:.80}"
    )


def _float(x: float) -> float | str:
    if math.isfinite(x):
        return float(x)
    return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")


def _numpy(value: Any, where: str) -> Any:
    import numpy as np

    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist(), where=where)
    if isinstance(value, np.generic):
        return to_jsonable(value.item(), where=where)
    raise InvalidArgument(f"{where}: cannot convert {type(value).__name__} to JSON")


def _sympy(value: Any) -> Any:
    import sympy

    if isinstance(value, sympy.Integer):
        return int(value)
    if isinstance(value, sympy.Float):
        return _float(float(value))
    if value is sympy.true or value is sympy.false:
        return bool(value)
    # Rationals and expressions keep their exact value as text rather than a rounded float.
    return str(value)
