"""The census of a scenario's choices: what fixes each key a check can read.

Every scenario key (:func:`apfcheck.scenario.model.scenario_keys`, the keys
:mod:`apfcheck.scenario.tracing` records) is one of:

- ``text``: fixed by the source text, a ``[[fixed]]`` entry with its section and quote, and the
  scenario holds the value the text gives;
- ``assumption``: declared by an ``[[assumptions]]`` table, through its readings (the ways the
  source can be read where it is silent or ambiguous, each citing the text it reads) or its
  ``keys`` (a choice declared but not varied);
- ``uncovered``: neither.  A check that reads such a key rests on a choice nobody declared,
  unless its result's evidence names the key as a claim-internal choice (``choices``); the
  runner records what is left in the result's ``robustness.undeclared``.

A family parameter the scenario leaves unset (``potential.kappa`` under the Khatib repulsion) is
no choice of its own: it is covered with the family key that makes it unused.

This module only reads scenarios; it never changes one and renders nothing.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Literal

from apfcheck.scenario.model import Scenario, scenario_keys, thaw

__all__ = ["CENSUS_KINDS", "Census", "CensusRow", "census", "undeclared"]

#: The kinds of row, in the order the table explains them.
CENSUS_KINDS = ("text", "assumption", "uncovered")


@dataclass(frozen=True)
class CensusRow:
    """What fixes one scenario key.

    Parameters
    ----------
    key
        Dotted scenario key (``"sim.dt"``) or ``"trees"`` / ``"fires"``.
    value
        The value the scenario uses, as plain TOML data (None when unset).
    kind
        ``"text"``, ``"assumption"`` or ``"uncovered"``.
    by
        What covers it: ``"fixed[2] §1.5"``, ``"assumption idle-rule"``; empty when uncovered.
    detail
        The quote, the reading in force and what it cites, or why the key is uncovered.
    readings
        Names of the other readings the sensitivity pass tries for this key (assumptions only).
    """

    key: str
    value: Any
    kind: Literal["text", "assumption", "uncovered"]
    by: str = ""
    detail: str = ""
    readings: tuple[str, ...] = ()

    def to_json_dict(self) -> dict[str, Any]:
        """The JSON form: ``key``, ``value``, ``kind``, ``by``, ``detail``, ``readings``."""
        return {"key": self.key, "value": self.value, "kind": self.kind, "by": self.by,
                "detail": self.detail, "readings": list(self.readings)}


@dataclass(frozen=True)
class Census:
    """The census of one scenario: one :class:`CensusRow` per scenario key, in key order.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> c = census(load_scenario("paper"))
    >>> c.uncovered
    ()
    >>> c.row("robots.count").kind, c.row("robots.count").by
    ('text', 'fixed[0] §1.5')
    """

    scenario: str
    rows: tuple[CensusRow, ...]

    def row(self, key: str) -> CensusRow:
        """The row of ``key``.

        Raises
        ------
        KeyError
            If ``key`` is not a scenario key.
        """
        for r in self.rows:
            if r.key == key:
                return r
        raise KeyError(key)

    @property
    def uncovered(self) -> tuple[str, ...]:
        """The keys that neither the text nor a declared assumption covers."""
        return tuple(r.key for r in self.rows if r.kind == "uncovered")

    def covered(self, key: str) -> bool:
        """Whether ``key`` (or the table or field it names) is covered."""
        return not any(_overlap(key, r.key) for r in self.rows if r.kind == "uncovered")

    def counts(self) -> dict[str, int]:
        """Rows per kind.

        Examples
        --------
        >>> from apfcheck.scenario import load_scenario
        >>> sum(census(load_scenario("paper")).counts().values()) == len(scenario_keys())
        True
        """
        out = dict.fromkeys(CENSUS_KINDS, 0)
        for r in self.rows:
            out[r.kind] += 1
        return out

    def to_json_dict(self) -> dict[str, Any]:
        """``{"scenario", "counts", "rows"}``."""
        return {"scenario": self.scenario, "counts": self.counts(),
                "rows": [r.to_json_dict() for r in self.rows]}


def _overlap(a: str, b: str) -> bool:
    return a == b or a.startswith(b + ".") or b.startswith(a + ".")


def _family_owner(key: str) -> str | None:
    """The family key a potential-family parameter belongs to (``potential.kappa`` ->
    ``potential.repulsive``), or None."""
    from apfcheck.scenario.families import FAMILY_KEYS

    section, _, name = key.partition(".")
    if section != "potential" or name not in FAMILY_KEYS:
        return None
    return f"potential.{FAMILY_KEYS[name][0]}"


def census(scenario: Scenario) -> Census:
    """Classify every scenario key of ``scenario`` (see the module docstring).

    Parameters
    ----------
    scenario
        A loaded scenario.

    Returns
    -------
    Census
    """
    from apfcheck.scenario.io import (
        _MISSING,
        _current,
        _document_with_defaults,
        alternative_readings,
    )

    doc = _document_with_defaults(scenario)

    def value_of(key: str) -> Any:
        v = _current(doc, key)
        return None if v is _MISSING else thaw(v)

    rows: dict[str, CensusRow] = {}
    deferred = []
    for key in scenario_keys():
        value = value_of(key)
        row = _text_row(scenario, key, value, doc) or _assumption_row(
            scenario, key, value, doc, alternative_readings)
        if row is None and value is None and _family_owner(key):
            deferred.append(key)
            continue
        rows[key] = row or CensusRow(key, value, "uncovered",
                                     detail=_why_uncovered(scenario, key, value, doc))
    for key in deferred:
        owner = rows[_family_owner(key)]  # type: ignore[index]
        family = value_of(_family_owner(key))  # type: ignore[arg-type]
        if owner.kind == "uncovered":
            rows[key] = CensusRow(key, None, "uncovered", detail=f"unset, and {owner.key} is "
                                  "uncovered")
        else:
            rows[key] = CensusRow(key, None, owner.kind, owner.by,
                                  f"unset: not a parameter of the {family!r} family "
                                  f"({owner.key})")
    return Census(scenario.name, tuple(rows[k] for k in scenario_keys()))


def _text_row(s: Scenario, key: str, value: Any, doc: Any) -> CensusRow | None:
    from apfcheck.scenario.io import _current, _same

    for k, f in enumerate(s.fixed):
        for fkey, fvalue in f.overrides:
            if _overlap(key, fkey) and _same(_current(doc, fkey), fvalue):
                return CensusRow(key, value, "text", f"fixed[{k}] {f.source}",
                                 f"'{f.quote}'")
    return None


def _assumption_row(s: Scenario, key: str, value: Any, doc: Any,
                    alternative_readings: Any) -> CensusRow | None:
    for a in s.assumptions:
        if not any(_overlap(key, k) for k in a.covers):
            continue
        others = alternative_readings(s, a)
        in_force = [r for r in a.readings if r not in others]
        read = any(_overlap(key, k) for r in a.readings for k, _ in r.overrides)
        if not read and any(_overlap(key, k) for k in a.keys):
            detail = "declared, not varied"
        elif in_force:
            r = in_force[0]
            sets = any(_overlap(key, k) for k, _ in r.overrides)
            cites = f"; cites {r.cites}" if r.cites else ""
            detail = (f"reading in force: {r.name}{cites}" if sets else
                      f"reading in force: {r.name}, which leaves it as the file has it")
        elif a.readings:
            detail = "the file's values match none of its readings"
        else:
            detail = "declared, not varied"
        varied = tuple(r.name for r in others if any(_overlap(key, k) for k, _ in r.overrides))
        return CensusRow(key, value, "assumption", f"assumption {a.id}", detail, varied)
    return None


def _why_uncovered(s: Scenario, key: str, value: Any, doc: Any) -> str:
    from apfcheck.scenario.io import _current, _same

    for k, f in enumerate(s.fixed):
        for fkey, fvalue in f.overrides:
            if _overlap(key, fkey) and not _same(_current(doc, fkey), fvalue):
                return (f"differs from the text: fixed[{k}] ({f.source}) gives "
                        f"{thaw(fvalue)!r}; restore it, or drop the key from that entry and "
                        "declare the departure in an assumption")
    return "no [[fixed]] entry and no assumption declares it"


def undeclared(scenario: Any, reads: Iterable[str], choices: Iterable[str] = ()) -> tuple[str, ...]:
    """The keys in ``reads`` that the census of ``scenario`` leaves uncovered and that are not
    among the claim-internal ``choices`` (keys the result's evidence names).

    A stand-in that is not a :class:`Scenario` has no census: nothing is reported for it.

    Examples
    --------
    >>> from apfcheck.scenario import loads_scenario
    >>> s = loads_scenario('name = "bare"')
    >>> undeclared(s, {"sim.dt", "sim.idle"}, choices={"sim.idle"})
    ('sim.dt',)
    """
    if not isinstance(scenario, Scenario):
        return ()
    c = _cached_census(scenario)
    chosen = set(choices)
    gaps = {key for key in reads if not c.covered(key)}
    return tuple(sorted(k for k in gaps if not any(_overlap(k, x) for x in chosen)))


_CACHE: dict[int, tuple[Scenario, Census]] = {}


def _cached_census(scenario: Scenario) -> Census:
    # Keyed by identity, not equality: hashing a scenario inside a traced block would record
    # every key as read.
    hit = _CACHE.get(id(scenario))
    if hit is not None and hit[0] is scenario:
        return hit[1]
    from apfcheck.scenario.tracing import _pause, _recording

    if _recording():
        with _pause():
            c = census(scenario)
    else:
        c = census(scenario)
    if len(_CACHE) > 64:
        _CACHE.clear()
    _CACHE[id(scenario)] = (scenario, c)
    return c
