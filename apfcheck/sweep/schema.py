"""What sweep cache entries, sweep tables and pavings may hold, and the checks that say so.

Everything a sweep reader takes from disk (a ``--resume`` cache entry, the rows and manifest
``apfcheck where`` draws, a paving from ``apfcheck region``) passes these checks first: a status
outside its verdict set, a number that is not finite where one must be, or a value of the wrong
type is refused here, so a tampered or damaged file never reaches a table or a report. The
checks only look at data; they read no file and render nothing.
"""

from __future__ import annotations

import enum
import json
import math
from collections.abc import Mapping
from typing import Any

from apfcheck.errors import InvalidArgument

__all__ = [
    "CACHED_STATUSES",
    "PAVING_STATUSES",
    "TABLE_STATUSES",
    "PavingStatus",
    "check_manifest",
    "check_paving",
    "check_record",
    "check_rows",
    "is_status_key",
    "loads_strict",
]

# The verdict sets are spelled out, not imported: apfcheck.claims takes 0.4 s to import and the
# readers here must stay light. tests/unit/sweep/test_schema.py keeps them equal to
# apfcheck.claims.verdict.Status, ROBUSTNESS_STATUSES and apfcheck.sweep.region.REGION_PARAMS.

#: Statuses a cached claim or measure record may hold (``ERROR`` is never cached).
CACHED_STATUSES = ("PROVED", "REFUTED", "NOT_REFUTED", "INCONCLUSIVE", "NOT_APPLICABLE")
#: Statuses a sweep table may hold: the cached ones, ``ERROR`` and ``INVALID`` (invalid point).
TABLE_STATUSES = (*CACHED_STATUSES, "ERROR", "INVALID")
class PavingStatus(enum.StrEnum):
    """What ``apfcheck region`` decided of a parameter box."""

    PROVED = "proved"
    REFUTED = "refuted"
    UNDECIDED = "undecided"


#: Statuses of a paving box, as written in a paving file.
PAVING_STATUSES = tuple(s.value for s in PavingStatus)
ROBUSTNESS_STATUSES = ("robust", "reading-dependent", "not-assessed")
_PAVING_PARAMS = ("k_rep", "rho0", "k_att", "kappa")
_MAX_TEXT = 10_000  # characters of one string in a cache record
_MAX_DEPTH = 12  # apfcheck region --depth


def is_status_key(key: str) -> bool:
    """Whether a record key or table column holds a verdict.

    Examples
    --------
    >>> [is_status_key(k) for k in ("thm1.convergence.status", "fire:1.no_false_minimum",
    ...                             "cbf.x.corrected_status", "cbf.x.message")]
    [True, True, True, False]
    """
    last = key.rsplit(".", 1)[-1]
    return last in ("status", "corrected_status", "no_false_minimum")


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not a JSON number")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"{text[:40]} is out of the float range")
    return value


def loads_strict(text: str | bytes) -> Any:
    """JSON without NaN, Infinity or numbers past the float range (``json.loads`` accepts
    ``NaN`` and reads ``1e999`` as infinity).

    Examples
    --------
    >>> loads_strict('{"a": [1, 2.5]}')
    {'a': [1, 2.5]}
    >>> loads_strict('{"a": NaN}')
    Traceback (most recent call last):
    ...
    ValueError: NaN is not a JSON number
    >>> loads_strict('[1e999]')
    Traceback (most recent call last):
    ...
    ValueError: 1e999 is out of the float range
    """
    return json.loads(text, parse_constant=_reject_constant, parse_float=_finite_float)


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _finite(v: Any) -> bool:
    if not _is_number(v):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:  # an int past the float range
        return False


def _plain(s: Any, limit: int = _MAX_TEXT) -> bool:
    """A string that prints as itself on one line (no ESC, BEL, CR, newline, ...)."""
    return isinstance(s, str) and len(s) <= limit and s.isprintable()


def check_record(item: str, record: Any) -> str | None:
    """Why a cache record of ``item`` (``claim:ID`` or ``measure:NAME``) is refused, or None.

    A record is a flat JSON object. Every key is plain text; every value is null, a boolean, an
    integer of at most 2**53, a finite float, or plain text (no control characters). Each
    status key (:func:`is_status_key`) holds one of :data:`CACHED_STATUSES`; ``robustness`` is
    one of ``robust``, ``reading-dependent``, ``not-assessed``; ``duration_s`` is finite and
    >= 0; a claim record has ``status``, ``robustness`` and ``message``.

    Examples
    --------
    >>> check_record("claim:a", {"status": "PROVED", "robustness": "robust", "message": "m"})
    >>> check_record("claim:a", {"status": "OK", "robustness": "robust", "message": ""})
    "status: expected one of PROVED, REFUTED, NOT_REFUTED, INCONCLUSIVE, NOT_APPLICABLE, got 'OK'"
    >>> check_record("measure:simulate", {"min_battery": float("nan")})
    'min_battery: expected a finite number, got nan'
    """
    if not isinstance(record, dict):
        return f"expected a JSON object, got {type(record).__name__}"
    kind, _, _ = item.partition(":")
    if kind == "claim":
        missing = [k for k in ("status", "robustness", "message") if k not in record]
        if missing:
            return f"missing {', '.join(missing)}"
    for key, value in record.items():
        if not _plain(key, 300):
            return f"key {_short(key)}: not plain text"
        if is_status_key(key):
            if value not in CACHED_STATUSES:
                return (f"{key}: expected one of {', '.join(CACHED_STATUSES)}, "
                        f"got {_short(value)}")
        elif key == "robustness":
            if value not in ROBUSTNESS_STATUSES:
                return (f"{key}: expected one of {', '.join(ROBUSTNESS_STATUSES)}, "
                        f"got {_short(value)}")
        elif key == "duration_s":
            if not (_finite(value) and value >= 0):
                return f"{key}: expected a finite number >= 0, got {_short(value)}"
        elif isinstance(value, float):
            if not math.isfinite(value):
                return f"{key}: expected a finite number, got {_short(value)}"
        elif isinstance(value, bool) or value is None:
            pass
        elif isinstance(value, int):
            if abs(value) > 2**53:
                return f"{key}: integer out of range, got {_short(value)}"
        elif isinstance(value, str):
            if not _plain(value):
                return f"{key}: not plain text, got {_short(value)}"
        else:
            return f"{key}: expected a number, a string or null, got {type(value).__name__}"
    return None


def _fail(where: str, key: str, what: str, value: Any) -> InvalidArgument:
    # Keys come from the file too: one line, control characters escaped, long ones cut.
    from apfcheck.textsafe import terminal_safe

    key = terminal_safe(key)
    key = key if len(key) <= 120 else key[:117] + "..."
    return InvalidArgument(terminal_safe(f"{where}: {key}: expected {what}, got {_short(value)}"))


def check_manifest(man: Any, where: str) -> None:
    """Refuse a ``sweep.json`` whose fields ``where`` relies on are missing or of a wrong type.

    ``where`` starts the one-line message (e.g. ``sweep 'DIR'``).

    Examples
    --------
    >>> check_manifest({"params": [{"path": "k", "lo": 0, "hi": "1"}], "table": "t",
    ...                 "base_scenario": "b"}, "sweep 'd'")
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: sweep 'd': params[0].hi: expected a finite number, got '1'
    """
    if not isinstance(man, dict):
        raise _fail(where, "sweep.json", "a JSON object", type(man).__name__)
    if not isinstance(man.get("base_scenario"), str):
        raise _fail(where, "base_scenario", "a string", man.get("base_scenario"))
    if not isinstance(man.get("table"), str):
        raise _fail(where, "table", "a file name", man.get("table"))
    params = man.get("params")
    if not isinstance(params, list) or not params:
        raise _fail(where, "params", "a non-empty list", params)
    for i, p in enumerate(params):
        if not isinstance(p, dict):
            raise _fail(where, f"params[{i}]", "an object", p)
        if not isinstance(p.get("path"), str) or not p["path"]:
            raise _fail(where, f"params[{i}].path", "a scenario key", p.get("path"))
        for k in ("lo", "hi"):
            if not _finite(p.get(k)):
                raise _fail(where, f"params[{i}].{k}", "a finite number", p.get(k))
        if p["lo"] > p["hi"]:
            raise _fail(where, f"params[{i}].lo", f"at most hi = {p['hi']!r}", p["lo"])
        if p.get("base") is not None and not _finite(p["base"]):
            raise _fail(where, f"params[{i}].base", "a finite number or null", p["base"])


def check_rows(rows: Any, man: Mapping[str, Any], column: str | None, where: str) -> None:
    """Refuse sweep rows that ``where`` cannot draw truthfully.

    Every status column (:func:`is_status_key`) of every row holds null or one of
    :data:`TABLE_STATUSES`; the swept keys (the first two of ``man["params"]``) are finite
    numbers; ``column``, if given, holds verdicts or finite numbers.

    Examples
    --------
    >>> man = {"params": [{"path": "k", "lo": 0, "hi": 1}]}
    >>> check_rows([{"k": 0.5, "c.status": "PROVED"}], man, "c.status", "sweep 'd'")
    >>> check_rows([{"k": 0.5, "c.status": "x\\" onclick=\\"y"}], man, None, "sweep 'd'")
    ... # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: sweep 'd': row 0: c.status: expected one of PROVED, ...
    """
    if not isinstance(rows, list):
        raise _fail(where, "table", "a list of rows", type(rows).__name__)
    paths = [p["path"] for p in man["params"][:2]]
    for i, row in enumerate(rows):
        if not isinstance(row, dict):
            raise _fail(where, f"row {i}", "an object", type(row).__name__)
        for key, value in row.items():
            if not isinstance(key, str):
                raise _fail(where, f"row {i}: column", "a string", key)
            if is_status_key(key) and value is not None and value not in TABLE_STATUSES:
                raise _fail(where, f"row {i}: {key}", f"one of {', '.join(TABLE_STATUSES)}",
                            value)
        for path in paths:
            if not _finite(row.get(path)):
                raise _fail(where, f"row {i}: {path}", "a finite number", row.get(path))
        if column is not None:
            value = row.get(column)
            if not (value is None or value in TABLE_STATUSES or _finite(value)):
                raise _fail(where, f"row {i}: {column}",
                            f"one of {', '.join(TABLE_STATUSES)} or a finite number", value)


def _interval(v: Any, *, strict: bool) -> bool:
    return (isinstance(v, list) and len(v) == 2 and all(_finite(x) for x in v)
            and (v[0] < v[1] if strict else v[0] <= v[1]))


def check_paving(pv: Any, where: str) -> None:
    """Refuse a paving document (``apfcheck region`` output) that is malformed or forged.

    ``kind`` is ``apfcheck.paving``; ``params`` are one or two distinct of ``k_rep``, ``rho0``,
    ``k_att``, and ``domain`` and every box's ``bounds`` give each a finite ``[lo, hi]``; every
    box ``status`` is one of :data:`PAVING_STATUSES`; ``depth`` is 0..12; the text fields are
    strings and every number shown is finite.

    Examples
    --------
    >>> check_paving({"kind": "apfcheck.paving"}, "paving 'p.json'")
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: paving 'p.json': scenario: expected a string, got None
    """
    if not isinstance(pv, dict) or pv.get("kind") != "apfcheck.paving":
        raise InvalidArgument(f"{where}: not an apfcheck region output")
    for key in ("scenario", "property"):
        if not isinstance(pv.get(key), str):
            raise _fail(where, key, "a string", pv.get(key))
    goals = pv.get("goals")
    if not isinstance(goals, list) or not all(isinstance(g, str) for g in goals):
        raise _fail(where, "goals", "a list of strings", goals)
    params = pv.get("params")
    if (not isinstance(params, list) or not 1 <= len(params) <= 2
            or len(set(map(str, params))) != len(params)
            or not all(p in _PAVING_PARAMS for p in params)):
        raise _fail(where, "params", f"one or two distinct of {', '.join(_PAVING_PARAMS)}",
                    params)
    domain = pv.get("domain")
    if not isinstance(domain, dict) or set(domain) != set(params):
        raise _fail(where, "domain", f"an interval for each of {', '.join(params)}", domain)
    for k, v in domain.items():
        if not _interval(v, strict=True):
            raise _fail(where, f"domain.{k}", "[lo, hi] with finite lo < hi", v)
    depth = pv.get("depth")
    if not (isinstance(depth, int) and not isinstance(depth, bool) and 0 <= depth <= _MAX_DEPTH):
        raise _fail(where, "depth", f"an integer in 0..{_MAX_DEPTH}", depth)
    base = pv.get("base", {})
    if not isinstance(base, dict) or not all(k in params and _finite(v) for k, v in base.items()):
        raise _fail(where, "base", "a finite value for some of the params", base)
    fractions = pv.get("fractions", {})
    if not isinstance(fractions, dict) or not all(
            k in PAVING_STATUSES and _finite(v) and 0 <= v <= 1 for k, v in fractions.items()):
        raise _fail(where, "fractions", "a share in [0, 1] per status", fractions)
    boxes = pv.get("boxes")
    if not isinstance(boxes, list):
        raise _fail(where, "boxes", "a list", type(boxes).__name__)
    for i, b in enumerate(boxes):
        at = f"boxes[{i}]"
        if not isinstance(b, dict):
            raise _fail(where, at, "an object", type(b).__name__)
        if b.get("status") not in PAVING_STATUSES:
            raise _fail(where, f"{at}.status", f"one of {', '.join(PAVING_STATUSES)}",
                        b.get("status"))
        bounds = b.get("bounds")
        if not isinstance(bounds, dict) or set(bounds) != set(params):
            raise _fail(where, f"{at}.bounds", f"an interval for each of {', '.join(params)}",
                        bounds)
        for k, v in bounds.items():
            if not _interval(v, strict=False):
                raise _fail(where, f"{at}.bounds.{k}", "[lo, hi] with finite lo <= hi", v)
        if not isinstance(b.get("detail"), str):
            raise _fail(where, f"{at}.detail", "a string", b.get("detail"))
        wp = b.get("witness_params")
        if wp is not None and not (isinstance(wp, dict) and all(
                isinstance(k, str) and _finite(v) for k, v in wp.items())):
            raise _fail(where, f"{at}.witness_params", "null or finite values by parameter", wp)
        if b["status"] == PavingStatus.REFUTED and not isinstance(wp, dict):
            raise _fail(where, f"{at}.witness_params", "the refuting parameters", wp)
