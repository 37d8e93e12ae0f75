"""Scenario TOML: parsing with full validation, dumping, presets, and sampled starts.

Every error is an :class:`~apfcheck.errors.InvalidScenario` whose one-line message names the
dotted TOML key and the value it got. Nothing else may escape :func:`parse` or
:func:`loads_scenario`, whatever the input (a Hypothesis fuzz test holds us to that).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import tomllib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import MISSING, fields
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from apfcheck.errors import InvalidScenario
from apfcheck.scenario import families, limits
from apfcheck.scenario.convert import array as _array
from apfcheck.scenario.convert import ident as _ident
from apfcheck.scenario.convert import nonempty_text as _nonempty_text
from apfcheck.scenario.convert import show as _show
from apfcheck.scenario.convert import text as _text
from apfcheck.scenario.model import (
    SECTIONS,
    Assumption,
    Fire,
    Fixed,
    Potential,
    Reading,
    Robots,
    Scenario,
    Table,
    Tree,
    Variant,
    scenario_keys,
    thaw,
)

__all__ = [
    "PRESETS",
    "alternative_readings",
    "apply_reading",
    "apply_variant",
    "derive",
    "dumps_scenario",
    "initial_positions",
    "load_scenario",
    "loads_scenario",
    "parse",
]

PRESETS = ("paper", "paper-code")


def _show_path(path: str) -> str:
    """A path for an error message, bounded like :func:`_show` but cut at its start, so the
    file's own name stays in view.

    >>> _show_path("/tmp/" + "d" * 100 + "/nope.toml")[-12:]
    "d/nope.toml'"
    """
    text = _show(path)
    if not text.endswith("..."):
        return text
    full = repr(path).replace("\n", " ")
    return full[0] + "..." + full[-76:]


class _Table:
    """A TOML table being read: tracks its dotted path and rejects unknown keys."""

    def __init__(self, raw: Any, path: str, allowed: tuple[str, ...]) -> None:
        if not isinstance(raw, Mapping):
            raise InvalidScenario(path, f"expected a table, got {_show(raw)}")
        unknown = [k for k in raw if k not in allowed]
        if unknown:
            name = str(unknown[0])
            if not name:
                raise InvalidScenario(path or "<document>", f"empty key \"\" is not allowed "
                                      f"(allowed here: {', '.join(allowed)})")
            # A quoted TOML key may hold any character or be huge: one line, bounded length.
            name = limits.shown_key(name)
            key = f"{path}.{name}" if path else name
            raise InvalidScenario(
                key, f"unknown key (allowed here: {', '.join(allowed)})"
            )
        self.raw = raw
        self.path = path

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def has(self, name: str) -> bool:
        return name in self.raw

    def get(self, name: str, default: Any, convert: Callable[[Any, str], Any]) -> Any:
        if name not in self.raw:
            return default
        return convert(self.raw[name], self.key(name))


def _freeze(value: Any) -> Any:
    """A TOML value made hashable: arrays become tuples, tables :class:`Table`."""
    if isinstance(value, Mapping):
        return Table(sorted((str(k), _freeze(v)) for k, v in value.items()))
    if isinstance(value, list | tuple):
        return tuple(_freeze(v) for v in value)
    return value


_thaw = thaw  # the inverse of _freeze: plain TOML values for dumping and merging


def _flatten(table: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    # Tables are walked into dotted keys; anything else (arrays of tables included) is a leaf.
    out: list[tuple[str, Any]] = []
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, Mapping):
            if not v:
                raise InvalidScenario(key, "expected a value, got an empty table")
            out.extend(_flatten(v, key))
        else:
            out.append((key, _freeze(v)))
    return out


def _overrides(t: _Table) -> tuple[tuple[str, Any], ...]:
    """The ``set`` table of a reading, fixed entry or variant, as sorted dotted overrides."""
    if not t.has("set"):
        raise InvalidScenario(t.key("set"), "missing required key")
    raw = t.raw["set"]
    if not isinstance(raw, Mapping) or not raw:
        raise InvalidScenario(t.key("set"),
                              f"expected a non-empty table of scenario keys, got {_show(raw)}")
    try:
        overrides = _flatten(raw)
    except InvalidScenario as exc:
        raise InvalidScenario(f"{t.key('set')}.{exc.key}", exc.detail) from None
    if any(k.split(".")[0] in _META_KEYS for k, _ in overrides):
        raise InvalidScenario(t.key("set"), f"may not set {', '.join(_META_KEYS)}")
    return tuple(sorted(overrides))


#: Top-level keys that describe the file rather than the model: nothing may set them.
_META_KEYS = ("name", "assumptions", "fixed", "variants")


def _reading(t: _Table) -> Reading:
    name = _require(t, "name", _ident)
    return Reading(name=name, overrides=_overrides(t),
                   cites=t.get("cites", "", _nonempty_text))


def _census_key(value: Any, key: str) -> str:
    text = _text(value, key)
    if text not in _CENSUS_KEYS:
        raise InvalidScenario(key, f"expected a scenario key such as 'sim.dt' or 'trees' "
                              f"(docs/scenario.md), got {_show(value)}")
    return text


_CENSUS_KEYS = frozenset(scenario_keys())


def _assumption(value: Any, key: str) -> Assumption:
    # A plain string (the older form) is an assumption without readings, numbered by position.
    if isinstance(value, str):
        index = int(key.rsplit("[", 1)[1].rstrip("]"))
        return Assumption(id=f"assumption-{index + 1}", text=_nonempty_text(value, key))
    t = _Table(value, key, ("id", "text", "readings", "keys"))
    readings = _parse_bodies(t.raw.get("readings", []), t.key("readings"), _reading,
                             ("name", "set", "cites"), cap=_MAX_READINGS,
                             cap_name="MAX_READINGS")
    names = [r.name for r in readings]
    for j, name in enumerate(names):
        if name in names[:j]:
            raise InvalidScenario(f"{t.key('readings')}[{j}].name",
                                  f"names a reading twice, got {_show(name)}")
    return Assumption(id=_require(t, "id", _ident), text=_require(t, "text", _nonempty_text),
                      readings=readings,
                      keys=t.get("keys", (), _array(_census_key)))


def _fixed(t: _Table) -> Fixed:
    return Fixed(source=_require(t, "source", _nonempty_text),
                 quote=_require(t, "quote", _nonempty_text), set=_overrides(t))


def _variant(t: _Table) -> Variant:
    return Variant(name=_require(t, "name", _ident), text=_require(t, "text", _nonempty_text),
                   set=_overrides(t))


def _variants(raw: Any) -> tuple[Variant, ...]:
    out = _parse_bodies(raw, "variants", _variant, ("name", "text", "set"),
                        cap=_MAX_READINGS, cap_name="MAX_READINGS")
    names = [v.name for v in out]
    for i, name in enumerate(names):
        if name in names[:i]:
            raise InvalidScenario(f"variants[{i}].name", f"names a variant twice, got "
                                  f"{_show(name)}")
    return out


def _touches(a: str, b: str) -> bool:
    """Whether two dotted keys overlap (equal, or one holds the other)."""
    return a == b or a.startswith(b + ".") or b.startswith(a + ".")


def _check_census(s: Scenario) -> None:
    """Where the text is explicit there is no reading: no reading sets, and no assumption
    declares, a key that a ``[[fixed]]`` entry fixes."""
    fixed = [(k, key, f) for k, f in enumerate(s.fixed) for key, _ in f.overrides]
    if not fixed:
        return

    def fixing(key: str) -> str | None:
        """Where the first ``[[fixed]]`` entry that fixes ``key`` is, else None."""
        return next((f"fixed[{k}], {f.source}" for k, fkey, f in fixed if _touches(key, fkey)),
                    None)

    for i, a in enumerate(s.assumptions):
        for j, r in enumerate(a.readings):
            for key, _ in r.overrides:
                if where := fixing(key):
                    raise InvalidScenario(
                        f"assumptions[{i}].readings[{j}].set.{key}",
                        f"fixed by the source text ({where}): where the text is explicit there "
                        "is no reading")
        for j, key in enumerate(a.keys):
            if where := fixing(key):
                raise InvalidScenario(
                    f"assumptions[{i}].keys[{j}]",
                    f"{key!r} is fixed by the source text ({where}); declare a key in one place")


#: Readings per assumption, and in a whole scenario: each one is validated by building the
#: scenario it gives, so their number bounds the work a file can ask for at load time.
_MAX_READINGS = 64
_MAX_ALL_READINGS = 256


def _assumptions(value: Any, key: str) -> tuple[Assumption, ...]:
    out = _array(_assumption)(value, key)
    total = sum(len(a.readings) for a in out)
    if total > _MAX_ALL_READINGS:
        raise InvalidScenario(key, f"{total} readings in all, over the limit of "
                              f"{_MAX_ALL_READINGS} (MAX_ALL_READINGS)")
    ids = [a.id for a in out]
    for i, ident in enumerate(ids):
        if ident in ids[:i]:
            raise InvalidScenario(f"{key}[{i}].id",
                                  f"names an assumption twice, got {_show(ident)}")
    return out


def _declared(cls: type, t: _Table, given: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The values of ``cls``'s fields read from table ``t``, in field order: each key through the
    converter its declaration names (:class:`~apfcheck.scenario.model.Key`), an absent key at
    its default (or refused, if it has none).  Fields in ``given`` were read already; fields
    without a converter are left to the builder that reads them (the potential families)."""
    out = dict(given or {})
    for f in fields(cls):
        key = f.metadata.get("key")
        if f.name in out or key is None or key.convert is None:
            continue
        if f.default is MISSING:
            out[f.name] = _require(t, f.name, key.convert)
        else:
            out[f.name] = t.get(f.name, f.default, key.convert)
    return out


def _section(cls: type, path: str) -> Callable[[Any], Any]:
    """The parser of the TOML table ``path`` that ``cls`` holds, generated from its fields."""

    def parse_table(raw: Any) -> Any:
        return cls(**_declared(cls, _Table(raw, path, tuple(f.name for f in fields(cls)))))

    parse_table.__name__ = f"_parse_{path}"
    return parse_table


def _body(cls: type) -> Callable[[_Table], Any]:
    """The builder of one table of an array of tables (a tree, a fire), from its fields."""
    return lambda t: cls(**_declared(cls, t))


_tree = _body(Tree)
_fire = _body(Fire)


def _parse_potential(raw: Any) -> Potential:
    t = _Table(raw, "potential", tuple(f.name for f in fields(Potential)))
    # The family keys have no converter of their own: the families read them together.
    return families.parse_family(t.raw, Potential(**_declared(Potential, t)))


def _parse_bodies(raw: Any, path: str, build: Callable[[_Table], Any],
                  allowed: tuple[str, ...], *, cap: int, cap_name: str) -> tuple:
    if not isinstance(raw, list):
        raise InvalidScenario(path, f"expected an array of tables ([[{path}]]), got {_show(raw)}")
    if len(raw) > cap:
        raise InvalidScenario(path, f"{len(raw)} entries, over the limit of {cap} ({cap_name})")
    return tuple(build(_Table(item, f"{path}[{i}]", allowed)) for i, item in enumerate(raw))


def _require(t: _Table, name: str, convert: Callable[[Any, str], Any]) -> Any:
    if not t.has(name):
        raise InvalidScenario(t.key(name), "missing required key")
    return convert(t.raw[name], t.key(name))


def _parse_robots(raw: Any) -> Robots:
    t = _Table(raw, "robots", tuple(f.name for f in fields(Robots)))
    d = Robots()
    # The per-robot keys are checked against robots.count as they are read, before the rest.
    count = t.get("count", d.count, _convert(Robots, "count"))
    if not t.has("battery") and count != d.count:
        raise InvalidScenario("robots.battery", f"required when robots.count={count} "
                              f"differs from the default {d.count}")
    given = {"count": count}
    for name in ("battery", "positions", "headings"):
        value = t.get(name, getattr(d, name), _convert(Robots, name))
        given[name] = _per_robot(value, count, f"robots.{name}")
    return Robots(**_declared(Robots, t, given))


#: The parser of each section table, in the order the sections are read (and their errors
#: found): generated from the field declarations, except the two sections whose keys are
#: read together.
_SECTION_PARSERS: dict[str, Callable[[Any], Any]] = {
    **{path: _section(cls, path) for path, cls in SECTIONS.items()},
    "potential": _parse_potential, "robots": _parse_robots,
}


def _convert(cls: type, name: str) -> Callable[[Any, str], Any]:
    return next(f.metadata["key"].convert for f in fields(cls) if f.name == name)


def _per_robot(values: Any, count: int, key: str) -> Any:
    if values is not None and len(values) != count:
        raise InvalidScenario(key, f"expected {count} entries (robots.count), got {len(values)}")
    return values


_TOP_KEYS = ("name", "description", "assumptions", "arena", "potential", "trees", "fires",
             "dock", "robots", "energy", "fire", "sim", "checks", "lyapunov",
             "cbf", "fixed", "variants")


def parse(doc: Mapping[str, Any], *, validate_readings: bool = True,
          geometry: bool = True) -> Scenario:
    """Validate a decoded TOML document and build the :class:`Scenario`.

    Parameters
    ----------
    doc
        The mapping ``tomllib.loads`` returns.
    validate_readings
        Also check that every assumption reading sets known keys to valid values.
    geometry
        Run the cross-field checks (bodies inside the arena, free starts, thresholds).

    Raises
    ------
    InvalidScenario
        On the first problem found, naming its key and value.

    Examples
    --------
    >>> s = parse({"name": "tiny", "robots": {"count": 1, "battery": [80]}})
    >>> s.robots.count
    1
    >>> parse({"name": "x", "potential": {"k_rep": -1}})
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidScenario: potential.k_rep: expected a number >= 0.0, got -1
    """
    top = _Table(doc, "", _TOP_KEYS)
    name = _require(top, "name", _text)
    if not name.strip():
        raise InvalidScenario("name", f"expected a non-empty string, got {_show(name)}")
    if not name.isprintable():
        # Names reach terminals and report headers: no escape sequences, bells or newlines.
        bad = next(c for c in name if not c.isprintable())
        raise InvalidScenario("name", f"control character {bad!r} is not allowed in a name, "
                              f"got {_show(name)}")
    parts = {key: build(doc.get(key, {})) for key, build in _SECTION_PARSERS.items()}
    scenario = Scenario(
        name=name,
        description=top.get("description", "", _text),
        assumptions=top.get("assumptions", (), _assumptions),
        trees=_parse_bodies(doc.get("trees", []), "trees", _tree, ("center", "radius"),
                            cap=limits.MAX_TREES, cap_name="MAX_TREES"),
        fires=_parse_bodies(doc.get("fires", []), "fires", _fire,
                            ("center", "radius", "intensity"), cap=limits.MAX_FIRES,
                            cap_name="MAX_FIRES"),
        lyapunov=families.parse_lyapunov(doc.get("lyapunov", [])),
        fixed=_parse_bodies(doc.get("fixed", []), "fixed", _fixed, ("source", "quote", "set"),
                            cap=_MAX_READINGS, cap_name="MAX_READINGS"),
        variants=_variants(doc.get("variants", [])),
        **parts,
    )
    if not geometry:
        return scenario
    _check_geometry(scenario)
    families.check_expression_domains(scenario)
    _check_census(scenario)
    if validate_readings:
        # Every reading, fixed entry and variant must set known keys to valid values; its
        # error names it.  Cross-field checks (starts inside the arena...) wait until a
        # reading is applied: a reading may not make the scenario itself invalid.
        sets = [(f"assumptions[{i}].readings[{j}]", r.overrides)
                for i, a in enumerate(scenario.assumptions) for j, r in enumerate(a.readings)]
        sets += [(f"variants[{k}]", v.overrides) for k, v in enumerate(scenario.variants)]
        sets += [(f"fixed[{k}]", f.overrides) for k, f in enumerate(scenario.fixed)]
        for where, overrides in sets:
            try:
                _apply(scenario, Reading("check", overrides), geometry=False)
            except InvalidScenario as exc:
                # What the text fixes need not fit a file that departs from it (the census
                # says so): a [[fixed]] entry only has to be valid on its own.
                if not where.startswith("fixed") or not _valid_alone(overrides):
                    raise InvalidScenario(f"{where}.set.{exc.key}", exc.detail) from None
    return scenario


def _valid_alone(overrides: tuple[tuple[str, Any], ...]) -> bool:
    doc: dict[str, Any] = {"name": "fixed"}
    for key, value in overrides:
        _merge(doc, key, value)
    try:
        parse(doc, validate_readings=False, geometry=False)
    except InvalidScenario:
        return False
    return True


def _merge(doc: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    node = doc
    for part in parts[:-1]:
        child = node.get(part)
        if not isinstance(child, dict):
            child = node[part] = {}
        node = child
    node[parts[-1]] = _thaw(value)


def apply_reading(scenario: Scenario, reading: Reading) -> Scenario:
    """The scenario with ``reading``'s keys set, validated like a file.

    Name, assumptions and the loader's identity (``preset``, ``source``) are kept, so the
    variant is the same scenario read another way.

    Raises
    ------
    InvalidScenario
        If the variant is not a valid scenario (the key is the overridden one).

    Examples
    --------
    >>> s = load_scenario("paper")
    >>> avoid = apply_reading(s, Reading("avoid", (("sim.idle", "avoid"),)))
    >>> s.sim.idle, avoid.sim.idle, avoid.name == s.name, avoid.preset
    ('stop', 'avoid', True, 'paper')
    """
    # The variant is the same scenario read another way: it keeps the loader's identity (the
    # preset it was loaded as, or its file), as it keeps its name.
    return derive(scenario, reading.overrides, keep_identity=True)


def apply_variant(scenario: Scenario, name: str) -> Scenario:
    """The scenario with the design variant ``name`` applied: a new scenario, not a reading.

    The variant departs from the source on purpose, so the result says so itself: it is named
    ``"<name>+<variant>"``, it declares the departure as an assumption ``variant-<name>`` over
    the keys the variant sets, those keys leave its ``[[fixed]]`` entries, and it lists no
    variants of its own.  It is never the preset it came from.

    Raises
    ------
    KeyError
        If the scenario has no variant ``name``.
    InvalidScenario
        If the varied scenario is not valid.

    Examples
    --------
    >>> s = load_scenario("paper")
    >>> v = apply_variant(s, "surface")
    >>> v.name, v.potential.distance, v.preset, v.assumption("variant-surface").keys
    ('paper+surface', 'surface', None, ('potential.distance',))
    """
    found = next((v for v in scenario.variants if v.name == name), None)
    if found is None:
        raise KeyError(name)
    keys = tuple(k for k, _ in found.overrides)
    doc = _to_document(scenario)
    for key, value in found.overrides:
        _merge(doc, key, value)
    doc["name"] = f"{scenario.name}+{name}"
    doc["variants"] = []
    doc["fixed"] = [entry for entry in (
        _fixed_table(Fixed(f.source, f.quote, tuple(
            (k, v) for k, v in f.overrides if not any(_touches(k, x) for x in keys))))
        for f in scenario.fixed) if entry["set"]]
    doc["assumptions"] = [*doc["assumptions"], {"id": f"variant-{name}", "text": found.text,
                                               "keys": list(keys)}]
    # The varied keys are the variant's now: readings of them would undo it.
    for a in doc["assumptions"]:
        if a.get("readings"):
            a["readings"] = [r for r in a["readings"] if not any(
                _touches(k, x) for k, _ in _flatten(r["set"]) for x in keys)]
    return parse(doc)


def _apply(scenario: Scenario, reading: Reading, *, geometry: bool) -> Scenario:
    # Only checks that the reading gives a valid variant, which is dropped: nothing to share.
    return _derive(scenario, reading.overrides, geometry=geometry, share=False)


def derive(base: Scenario | Mapping[str, Any],
           overrides: Mapping[str, Any] | Iterable[tuple[str, Any]] = (), *,
           keep_identity: bool = False, drop_readings: bool = False,
           validate_readings: bool = False, geometry: bool = True) -> Scenario:
    """The variant of ``base`` with the dotted keys of ``overrides`` set, validated as a file is.

    Every way of making one scenario from another goes through here: a reading
    (:func:`apply_reading`), ``apfcheck.sim.with_overrides``, a sweep point, a falsify draw.
    The variant is ``base``'s TOML document with the keys set, parsed again, so every value
    passes its key's converter and the cross-field checks run again (bodies inside the arena,
    one battery per robot, thresholds, free starts); the error names the key as a file's would.

    Parameters
    ----------
    base
        A scenario, or its TOML document (as the dumper builds it; it is not modified).
    overrides
        ``{dotted_key: value}`` or ``(dotted_key, value)`` pairs; a TOML value (arrays as
        lists or tuples), or for ``assumptions`` a tuple of :class:`Assumption`.  A key's part
        that is an integer indexes an array (``"trees.0.radius"``); an array such as ``trees``
        is replaced whole.
    keep_identity
        Keep ``base``'s ``preset`` and ``source``: the variant is the same scenario read another
        way (a reading).  Otherwise it is a new scenario and never a preset.
    drop_readings
        Drop the assumption readings that set an overridden key: the variant decides that key
        itself (a sweep point), so the sensitivity pass must not overwrite it.
    validate_readings, geometry
        As for :func:`parse`.

    Tables the variant shares with ``base`` (equal values) are ``base``'s own objects, so a
    batch of variants converts them once.  Deriving is not a read of ``base``: like loading,
    it is not recorded by :func:`~apfcheck.scenario.tracing.record_reads`; the variant's own
    reads are.

    Raises
    ------
    InvalidScenario
        If the variant is not a valid scenario.

    Examples
    --------
    >>> s = load_scenario("paper")
    >>> v = derive(s, {"sim.steps": 10, "trees.0.radius": 0.06})
    >>> v.sim.steps, v.trees[0].radius, v.preset, v.potential is s.potential
    (10, 0.06, None, True)
    >>> derive(s, {"energy.low_threshold": 100.0})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidScenario: energy.low_threshold: must be below ..., got 100.0
    """
    return _derive(base, overrides, keep_identity=keep_identity, drop_readings=drop_readings,
                   validate_readings=validate_readings, geometry=geometry, share=True)


def _derive(base: Scenario | Mapping[str, Any],
            overrides: Mapping[str, Any] | Iterable[tuple[str, Any]], *,
            keep_identity: bool = False, drop_readings: bool = False,
            validate_readings: bool = False, geometry: bool = True, share: bool) -> Scenario:
    from apfcheck.scenario.tracing import _pause

    pairs = list(overrides.items() if isinstance(overrides, Mapping) else overrides)
    with _pause():
        doc = copy.deepcopy(dict(base)) if isinstance(base, Mapping) else _to_document(base)
        for key, value in pairs:
            _set(doc, key, value)
        if drop_readings:
            _drop_readings(doc, [key for key, _ in pairs])
        variant = parse(doc, validate_readings=validate_readings, geometry=geometry)
        if isinstance(base, Scenario) and share:
            variant = _shared(base, variant)
    if keep_identity and isinstance(base, Scenario):
        return _mark(variant, preset=getattr(base, "preset", None),
                     source=getattr(base, "source", None))
    return variant


def _set(doc: dict[str, Any], key: str, value: Any) -> None:
    # As _merge, but an integer part indexes an array on the way (a sweep's "trees.0.radius").
    *head, last = key.split(".")
    node: Any = doc
    for part in head:
        if isinstance(node, list) and part.isdigit():
            node = node[int(part)]
            continue
        child = node.get(part)
        if not isinstance(child, dict | list):
            child = node[part] = {}
        node = child
    if isinstance(value, tuple) and value and all(isinstance(v, Assumption) for v in value):
        value = [_assumption_table(a) for a in value]  # a record of assumptions, as dumped
    if isinstance(node, list) and last.isdigit():
        node[int(last)] = _thaw(value)
    else:
        node[last] = _thaw(value)


def _set_keys(table: Mapping[str, Any], prefix: str = "") -> list[str]:
    out: list[str] = []
    for k, v in table.items():
        out += _set_keys(v, f"{prefix}{k}.") if isinstance(v, Mapping) else [f"{prefix}{k}"]
    return out


def _drop_readings(doc: dict[str, Any], keys: list[str]) -> None:
    for a in doc.get("assumptions", ()):
        if isinstance(a, Mapping) and a.get("readings"):
            a["readings"] = [r for r in a["readings"] if not any(
                _touches(k, x) for k in _set_keys(r.get("set", {})) for x in keys)]


def _shared(base: Scenario, variant: Scenario) -> Scenario:
    """``variant`` holding ``base``'s own objects where the two are equal."""
    same = {f.name: getattr(base, f.name) for f in fields(Scenario)
            if f.init and getattr(base, f.name) is not getattr(variant, f.name)
            and getattr(base, f.name) == getattr(variant, f.name)}
    return dataclasses.replace(variant, **same) if same else variant


def _current(doc: Mapping[str, Any], key: str) -> Any:
    node: Any = doc
    for part in key.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return _MISSING
        node = node[part]
    return _freeze(node)


_MISSING = object()


def alternative_readings(scenario: Scenario, assumption: Assumption) -> tuple[Reading, ...]:
    """The readings of ``assumption`` other than the one in force in ``scenario``.

    The reading in force is one whose every key already has its value in the scenario (as
    dumped, so defaults count); the others are the alternatives a sensitivity pass tries.

    Examples
    --------
    >>> s = load_scenario("paper")
    >>> [r.name for r in alternative_readings(s, s.assumption("idle-rule"))]
    ['avoid']
    """
    doc = _document_with_defaults(scenario)
    return tuple(r for r in assumption.readings
                 if not all(_same(_current(doc, k), v) for k, v in r.overrides))


def _same(a: Any, b: Any) -> bool:
    if a is _MISSING:
        return False
    # TOML integers and floats compare by value (1 == 1.0), as the loader reads them.
    return a == b


def _document_with_defaults(scenario: Scenario) -> dict[str, Any]:
    doc = _to_document(scenario)
    # Keys left unset (None) read as absent; fill in the values they stand for.
    doc.setdefault("cbf", {}).setdefault("d_min", scenario.cbf_d_min)
    doc.setdefault("energy", {}).setdefault("reference", scenario.energy_reference)
    # The potential families are dropped from a dump when they hold the paper's laws.
    doc.setdefault("potential", {}).setdefault("attractive", scenario.potential.attractive)
    doc["potential"].setdefault("repulsive", scenario.potential.repulsive)
    doc.setdefault("trees", [])
    doc.setdefault("fires", [])
    return doc


def _check_geometry(s: Scenario) -> None:
    """Cross-field checks: bodies inside the arena, starts free and disjoint, sane thresholds."""
    arena = s.arena
    for i, tree in enumerate(s.trees):
        if not arena.contains(tree.center):
            raise InvalidScenario(f"trees[{i}].center",
                                  f"lies outside arena.bounds {list(arena.bounds)}, "
                                  f"got {list(tree.center)}")
    for i, fire in enumerate(s.fires):
        if not arena.contains(fire.center):
            raise InvalidScenario(f"fires[{i}].center",
                                  f"lies outside arena.bounds {list(arena.bounds)}, "
                                  f"got {list(fire.center)}")
    if not arena.contains(s.dock.center):
        raise InvalidScenario("dock.center", f"lies outside arena.bounds {list(arena.bounds)}, "
                              f"got {list(s.dock.center)}")
    e = s.energy
    if e.low_threshold >= e.recharge_to:
        raise InvalidScenario("energy.low_threshold",
                              f"must be below energy.recharge_to={e.recharge_to}, "
                              f"got {e.low_threshold}")
    for i, level in enumerate(s.robots.battery):
        if level > e.recharge_to:
            raise InvalidScenario(f"robots.battery[{i}]",
                                  f"exceeds energy.recharge_to={e.recharge_to}, got {level}")
    # Sampled starts lie in the arena; listed ones may use the checks.bounds box too.
    listed = s.robots.positions is not None
    room = _start_room(s) if listed else arena.bounds
    capacity = limits.arena_capacity(room, s.robots.radius)
    if s.robots.count > capacity:
        where = (f"the box of arena.bounds and checks.bounds {list(room)}" if listed
                 else f"arena.bounds {list(arena.bounds)}")
        raise InvalidScenario("robots.count", f"{s.robots.count} robot bodies of radius "
                              f"{s.robots.radius} cannot fit in {where} (at most {capacity}), "
                              f"got {s.robots.count}")
    if s.robots.positions is not None:
        _check_starts(s, np.asarray(s.robots.positions, dtype=float), "robots.positions")
    targets = s.sim.startup_targets
    if targets is not None and len(targets) != s.robots.count:
        raise InvalidScenario("sim.startup_targets", f"expected {s.robots.count} entries "
                              f"(robots.count), got {len(targets)}")


def _neighbours(points: np.ndarray, reach: float):
    """``(near, counts)`` for ``points``: ``near(x)`` lists the indices within ``reach`` of
    ``x`` in increasing order; ``counts(xs)`` how many there are per query (None when small).

    Large inputs use a k-d tree, so the work is near-linear and all pairs are never built at
    once (10,000 robots stacked on one point would be 5e7 pairs).  Queries are a hair wider
    than ``reach`` and callers decide with the exact gap, so rounding cannot hide a contact.
    """
    wide = reach * (1 + 1e-9) + 1e-12
    if len(points) <= 64:
        def near(x: np.ndarray) -> list[int]:
            d = np.sqrt(((points - x) ** 2).sum(axis=1))
            return np.flatnonzero(d <= wide).tolist()

        return near, None
    from scipy.spatial import cKDTree

    kd = cKDTree(points)

    def near_kd(x: np.ndarray) -> list[int]:
        return sorted(kd.query_ball_point(x, wide))

    def counts(queries: np.ndarray) -> np.ndarray:
        return np.asarray(kd.query_ball_point(queries, wide, return_length=True))

    return near_kd, counts


def _first_fault(starts: np.ndarray, others: np.ndarray, reach: float,
                 gap: Callable[[int, int], float], *, self_pairs: bool
                 ) -> tuple[int, int, float] | None:
    """The first start ``i`` (in order) with an ``others[j]`` at ``gap(i, j) <= 0``, as
    ``(i, smallest such j, gap)``; with ``self_pairs`` only ``j < i`` counts."""
    near, counts = _neighbours(others, reach)
    if counts is None:
        candidates: list[int] = list(range(len(starts)))
    else:
        candidates = np.flatnonzero(counts(starts) >= (2 if self_pairs else 1)).tolist()
    for i in candidates:
        for j in near(starts[i]):
            if self_pairs and j >= i:
                break
            g = gap(i, j)
            if g <= 0:
                return i, j, g
    return None


def _start_room(s: Scenario) -> tuple[float, float, float, float]:
    """The box covering arena.bounds and checks.bounds, where listed starts may lie."""
    ax0, ax1, ay0, ay1 = s.arena.bounds
    cx0, cx1, cy0, cy1 = s.checks.bounds
    return (min(ax0, cx0), max(ax1, cx1), min(ay0, cy0), max(ay1, cy1))


def _check_starts(s: Scenario, starts: np.ndarray, key: str) -> None:
    """Every listed start: body inside the arena, not overlapping or touching a tree or another
    robot.  Touching counts: with ``distance = "surface"`` a gap of 0 is the potential's pole,
    where the force is undefined.  The first robot (in order) at fault is reported; for it the
    arena comes before trees before robots, each by smallest index."""
    r = s.robots.radius
    n = len(starts)
    # A listed start may lie anywhere in the box covering arena.bounds and checks.bounds:
    # the Robotarium places robots in its own area, larger than the forest's.
    xmin, xmax, ymin, ymax = _start_room(s)
    inside = ((starts[:, 0] >= xmin + r) & (starts[:, 0] <= xmax - r)
              & (starts[:, 1] >= ymin + r) & (starts[:, 1] <= ymax - r))
    outside = np.flatnonzero(~inside)
    i_arena = int(outside[0]) if len(outside) else n
    tree_fault = None
    if s.trees:
        centers = np.array([t.center for t in s.trees], dtype=float)
        radii = [t.radius for t in s.trees]
        tree_fault = _first_fault(
            starts[:i_arena], centers, max(radii) + r,
            lambda i, j: math.dist(starts[i], centers[j]) - radii[j] - r, self_pairs=False)
    i_tree = tree_fault[0] if tree_fault else n
    robot_fault = _first_fault(starts[:min(i_arena, i_tree) + 1], starts, 2 * r,
                               lambda i, j: math.dist(starts[i], starts[j]) - 2 * r,
                               self_pairs=True)
    i_robot = robot_fault[0] if robot_fault else n
    first = min(i_arena, i_tree, i_robot)
    if first == n:
        return
    got = f"got {starts[first].tolist()}"
    if first == i_arena:
        # The whole body must start inside, as for sampled starts.
        raise InvalidScenario(f"{key}[{first}]", f"robot body (radius {r}) is not inside "
                              f"arena.bounds {list(s.arena.bounds)} or checks.bounds "
                              f"{list(s.checks.bounds)}, {got}")
    if first == i_tree:
        _, j, g = tree_fault
        raise InvalidScenario(f"{key}[{first}]",
                              f"robot body overlaps or touches trees[{j}] (gap {g:.4g}), {got}")
    _, j, g = robot_fault
    raise InvalidScenario(f"{key}[{first}]",
                          f"robot body overlaps or touches robot {j} (gap {g:.4g}), {got}")


def _hypot(dx: float, dy: float) -> float:
    return math.sqrt(dx * dx + dy * dy)


def initial_positions(scenario: Scenario, *, max_tries: int = 100_000) -> np.ndarray:
    """Start positions, shape ``(n_robots, 2)``: the listed ones, or a seeded draw.

    The draw is uniform over the arena shrunk by the robot radius, rejecting any start whose
    body overlaps a tree or an earlier robot, with ``numpy.random.default_rng(sim.seed)``. The
    same scenario therefore always gives the same starts.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> p = initial_positions(load_scenario("paper"))
    >>> p.shape
    (5, 2)
    >>> bool((initial_positions(load_scenario("paper")) == p).all())
    True
    """
    if scenario.robots.positions is not None:
        return np.asarray(scenario.robots.positions, dtype=float)
    rng = np.random.default_rng(scenario.sim.seed)
    xmin, xmax, ymin, ymax = scenario.arena.bounds
    r = scenario.robots.radius
    count = scenario.robots.count
    # Clearances in plain floats: a handful of robots and trees is far cheaper in scalar
    # Python than in small numpy calls (sqrt(dx*dx + dy*dy) is what numpy's norm computes).
    trees = [(t.center[0], t.center[1], t.radius + r) for t in scenario.trees]
    chosen: list[tuple[float, float]] = []
    tries, block = 0, 64
    # Candidates are drawn in blocks: the generator yields the same stream as one draw per
    # try, so the starts are unchanged.
    while len(chosen) < count and tries < max_tries:
        k = min(block, max_tries - tries)
        candidates = rng.uniform([xmin + r, ymin + r], [xmax - r, ymax - r], size=(k, 2))
        tries += k
        for x, y in candidates.tolist():
            # Touching is refused as overlapping is (the pole of the surface distance).
            if any(_hypot(tx - x, ty - y) <= reach for tx, ty, reach in trees):
                continue
            if any(_hypot(cx - x, cy - y) <= 2 * r for cx, cy in chosen):
                continue
            chosen.append((x, y))
            if len(chosen) == count:
                break
    if len(chosen) < scenario.robots.count:
        raise InvalidScenario("robots.positions",
                              f"could not sample {scenario.robots.count} free starts "
                              f"in {max_tries} tries; list them explicitly")
    return np.array(chosen)


def loads_scenario(text: str) -> Scenario:
    """Parse and validate scenario TOML text.

    The same text gives the same scenario, so a text parsed before is not parsed again (the
    claims reload the scenarios of their witnesses and re-checks many times, and each load
    validates every reading by building its variant).  Each call returns its own copy: the
    loader marks a scenario with where it came from.

    Examples
    --------
    >>> loads_scenario('name = "a"\\n[sim]\\ndt = nan')
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidScenario: sim.dt: expected a finite number, got nan
    >>> a = loads_scenario('name = "a"')
    >>> b = loads_scenario('name = "a"')
    >>> a == b and a is not b
    True
    """
    from apfcheck.scenario.tracing import _pause

    if not isinstance(text, str):
        raise InvalidScenario("scenario", f"expected TOML text, got {type(text).__name__}")
    # Parsing reads the new scenario, not the audited one (whose keys went into the text when
    # it was dumped): not recorded, so a cached load and a fresh one record the same keys.
    with _pause():
        if len(text) > _CACHED_TEXT_BYTES:
            return _loads_scenario.__wrapped__(text)
        return copy.copy(_loads_scenario(text))


#: Longest text the load cache keeps (a scenario is a few KiB; a robot list near the limits
#: would hold megabytes per entry).
_CACHED_TEXT_BYTES = 262_144


# Only valid texts are kept (an exception is not cached); a Scenario is frozen, and each
# caller gets a shallow copy, so no caller sees another's marks.
@functools.lru_cache(maxsize=256)
def _loads_scenario(text: str) -> Scenario:
    if len(text) > limits.MAX_FILE_BYTES:
        raise InvalidScenario("scenario", f"text of {len(text)} characters, over the limit of "
                              f"{limits.MAX_FILE_BYTES} (MAX_FILE_BYTES)")
    # A UTF-8 byte-order mark is allowed at the start (editors on Windows write one).
    text = text.removeprefix("\ufeff")
    limits.prescan(text)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        message = _show_line(str(exc))
        if message.endswith("(at end of document)"):
            # Every message should say where; the end of a truncated file is a place too.
            message = message[:-1] + f", {limits.position(text, len(text))})"
        raise InvalidScenario("", f"not valid TOML: {message}") from None
    except RecursionError:
        raise InvalidScenario("", "not valid TOML: nested too deeply") from None
    except ValueError as exc:
        # int() refuses literals over Python's digit limit with a plain ValueError.
        where = limits.long_digit_run(text)
        if where is not None:
            raise InvalidScenario(where, f"integer literal of more than "
                                  f"{limits.TOML_MAX_INT_DIGITS} digits "
                                  "(TOML_MAX_INT_DIGITS)") from None
        raise InvalidScenario("", f"not valid TOML: {_show_line(str(exc))}") from None
    return parse(doc)


def _show_line(message: str) -> str:
    first = message.splitlines()[0] if message else "unreadable"
    return first if len(first) <= 200 else first[:200] + "... (truncated)"


def load_scenario(ref: str | Path) -> Scenario:
    """Load a preset by name (``paper``, ``paper-code``) or a scenario TOML file by path.

    Only a preset loaded by its name carries ``Scenario.preset``; a file gets
    ``Scenario.source`` (the path as given) and is never a preset, whatever its ``name``.

    Raises
    ------
    InvalidScenario
        If ``ref`` is neither a preset nor a readable file, or the file is invalid.
    """
    if isinstance(ref, str) and ref in PRESETS:
        text = resources.files("apfcheck.scenario").joinpath(f"presets/{ref}.toml").read_text(
            encoding="utf-8")
        return _mark(loads_scenario(text), preset=ref)
    path = Path(ref)
    shown = _show_path(str(ref))
    try:
        data = limits.read_scenario_bytes(path, shown)
    except FileNotFoundError:
        raise InvalidScenario("scenario", f"no such preset or file: {shown} "
                              f"(presets: {', '.join(PRESETS)})") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InvalidScenario("scenario", f"file is not UTF-8 text (byte {exc.start}): "
                              f"{shown}") from None
    return _mark(loads_scenario(text), source=str(ref))


def _mark(scenario: Scenario, *, preset: str | None = None,
          source: str | None = None) -> Scenario:
    # Frozen and init=False: only the loader writes these, after validation.
    object.__setattr__(scenario, "preset", preset)
    object.__setattr__(scenario, "source", source)
    return scenario


def _to_document(s: Scenario) -> dict[str, Any]:
    def table(obj: Any, skip_none: bool = True) -> dict[str, Any]:
        out = {}
        for f in fields(obj):
            value = getattr(obj, f.name)
            if value is None and skip_none:
                continue
            out[f.name] = _plain(value)
        return out

    doc: dict[str, Any] = {"name": s.name, "description": s.description,
                           "assumptions": [_assumption_table(a) for a in s.assumptions]}
    doc["arena"] = table(s.arena)
    doc["potential"] = families.dump_family(table(s.potential))
    doc["trees"] = [table(t) for t in s.trees]
    doc["fires"] = [table(f) for f in s.fires]
    doc["dock"] = table(s.dock)
    doc["robots"] = table(s.robots)
    doc["energy"] = table(s.energy)
    doc["fire"] = table(s.fire)
    doc["sim"] = table(s.sim)
    doc["checks"] = table(s.checks)
    doc["cbf"] = table(s.cbf)
    if not doc["trees"]:
        del doc["trees"]
    if not doc["fires"]:
        del doc["fires"]
    if s.lyapunov:
        doc["lyapunov"] = families.dump_lyapunov(s.lyapunov)
    if s.fixed:
        doc["fixed"] = [_fixed_table(f) for f in s.fixed]
    if s.variants:
        doc["variants"] = [{"name": v.name, "text": v.text, "set": _nested(v.overrides)}
                           for v in s.variants]
    return doc


def _nested(overrides: tuple[tuple[str, Any], ...]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in overrides:
        _merge(out, key, value)
    return out


def _fixed_table(f: Fixed) -> dict[str, Any]:
    return {"source": f.source, "quote": f.quote, "set": _nested(f.overrides)}


def _assumption_table(a: Assumption) -> dict[str, Any]:
    out: dict[str, Any] = {"id": a.id, "text": a.text}
    if a.keys:
        out["keys"] = list(a.keys)
    if a.readings:
        readings = []
        for r in a.readings:
            reading: dict[str, Any] = {"name": r.name}
            if r.cites:
                reading["cites"] = r.cites
            reading["set"] = _nested(r.overrides)
            readings.append(reading)
        out["readings"] = readings
    return out


def _plain(value: Any) -> Any:
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    return value


def dumps_scenario(scenario: Scenario) -> str:
    """Serialise a scenario to TOML that :func:`loads_scenario` reads back to an equal one.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> s = load_scenario("paper-code")
    >>> loads_scenario(dumps_scenario(s)) == s
    True
    """
    return tomli_w.dumps(_to_document(scenario))
