"""``apfcheck scenario show --annotated`` and ``--census``: a scenario explained, key by key.

The explanations are the keys' declarations on the model (:mod:`apfcheck.scenario.schema`), the
same that docs/scenario.md's tables are generated from, so the annotated output and the
reference never disagree, and an installed package (which has no docs/) still explains every
key.  Keys a scenario leaves at ``None`` (``robots.positions`` when starts are sampled) are
printed as comments holding the value that will be used, so the output still loads back to the
same scenario.  This module
only formats text; it never validates or changes a scenario.
"""

from __future__ import annotations

import dataclasses
import re
import textwrap
import tomllib
import typing
from dataclasses import fields
from pathlib import Path
from typing import Any

import tomli_w

__all__ = ["annotated_toml", "census_text", "key_notes"]

_ROW = re.compile(r"^\|\s*`([A-Za-z0-9_.\[\]]+)`\s*\|(.*)\|\s*$")
_WIDTH = 96


def key_notes(doc: Path | None = None) -> dict[str, dict[str, str]]:
    """Per dotted key, the cells of its row: from the declarations on the model, or from the
    key tables of the markdown file ``doc`` (empty if it cannot be read).

    Examples
    --------
    >>> notes = key_notes()
    >>> notes["sim.filter"]["default"]
    '`"none"`'
    """
    if doc is None:
        from apfcheck.scenario.schema import key_notes as declared_notes

        return declared_notes()
    path = doc
    try:
        text = path.read_text(encoding="utf-8")
    except OSError:
        return {}
    out: dict[str, dict[str, str]] = {}
    for line in text.splitlines():
        m = _ROW.match(line)
        if m:
            cells = [c.strip() for c in m.group(2).split(" | ")]
            if len(cells) == 5:
                out[m.group(1)] = dict(zip(("type", "unit", "range", "default", "meaning"),
                                           cells, strict=True))
    return out


def _plain(text: str) -> str:
    return text.replace("`", "").replace("\\|", "|")


def _comment(key: str, notes: dict[str, dict[str, str]]) -> list[str]:
    row = notes.get(key)
    if row is None:
        return []
    facts = [row["type"]]
    if row["unit"] not in ("-", ""):
        facts.append(f"unit {row['unit']}")
    if row["range"] not in ("-", "", "any"):
        facts.append(row["range"])
    facts.append(f"default {row['default']}")
    text = f"{_plain(row['meaning'])} [{_plain('; '.join(facts))}]"
    return textwrap.wrap(text, _WIDTH - 2, initial_indent="# ", subsequent_indent="# ",
                         break_on_hyphens=False)


def _inline(value: Any) -> str:
    if isinstance(value, list):
        return "[" + ", ".join(_inline(v) for v in value) + "]"
    if isinstance(value, dict):
        # Inline tables with dotted keys, as the presets write a reading's `set`.
        return "{ " + ", ".join(f"{k} = {_inline(v)}" for k, v in _dotted(value)) + " }"
    return tomli_w.dumps({"v": value})[len("v = "):].rstrip("\n")


def _dotted(table: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else k
        out += _dotted(v, key) if isinstance(v, dict) and v else [(key, v)]
    return out


def _is_table(value: Any) -> bool:
    return isinstance(value, dict) or (isinstance(value, list) and bool(value)
                                       and all(isinstance(v, dict) for v in value))


def _value_line(name: str, value: Any) -> str:
    # Numbers and points stay on one line; long lists of strings keep one item per line.
    if isinstance(value, list) and not any(isinstance(v, str) for v in value):
        return f"{name} = {_inline(value)}"
    return tomli_w.dumps({name: value}).rstrip("\n")


def _array_item_class(scenario, name: str) -> type | None:
    """The dataclass of an array-of-tables field (``trees``, ``fires``, ...), else None."""
    hint = typing.get_type_hints(type(scenario)).get(name)
    if typing.get_origin(hint) is tuple:
        args = [a for a in typing.get_args(hint) if a is not Ellipsis]
        if len(args) == 1 and dataclasses.is_dataclass(args[0]):
            return args[0]
    return None


def annotated_toml(scenario, *, notes: dict[str, dict[str, str]] | None = None) -> str:
    """The scenario as TOML, each key preceded by its declared description (the row of
    ``docs/scenario.md``).

    Sampled start positions are written as a commented ``positions = ...`` line with the
    starts ``sim.seed`` gives, so uncommenting it fixes them and leaving it changes nothing.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario, loads_scenario
    >>> s = load_scenario("paper")
    >>> text = annotated_toml(s)
    >>> loads_scenario(text) == s
    True
    >>> [line for line in text.splitlines() if line.startswith("# positions = ")][:1]
    ... # doctest: +ELLIPSIS
    ['# positions = [[...]]']
    """
    from apfcheck.scenario import dumps_scenario, initial_positions

    notes = key_notes() if notes is None else notes
    doc = tomllib.loads(dumps_scenario(scenario))
    lines = ["# apfcheck scenario: every key with its meaning [type; unit; range; default].",
             "# The full reference is docs/scenario.md. This file loads back unchanged."]
    if not notes:
        lines.append("# (docs/scenario.md was not found: descriptions are left out.)")
    lines.append("")
    tables = {f.name: f for f in fields(scenario)}
    for name in tables:
        if name not in doc and _array_item_class(scenario, name) is None:
            continue
        value = doc.get(name)
        if isinstance(value, dict):
            lines += ["", f"[{name}]"]
            section = getattr(scenario, name)
            for sub in fields(section):
                key = f"{name}.{sub.name}"
                lines += _comment(key, notes)
                if sub.name in value:
                    lines.append(_value_line(sub.name, value[sub.name]))
                elif key == "robots.positions":
                    starts = [[float(x), float(y)] for x, y in initial_positions(scenario)]
                    lines.append("# Not set: the starts sim.seed gives are (uncomment to fix them)")
                    lines.append("# " + _value_line("positions", starts))
        elif _array_item_class(scenario, name) is not None:
            items = value or []
            item_fields = [f.name for f in fields(_array_item_class(scenario, name))]
            if not items:
                lines += ["", f"# no [[{name}]] tables in this scenario"]
            for k, item in enumerate(items):
                lines.append("")
                if k == 0:
                    for sub in item_fields:
                        lines += _comment(f"{name}[].{sub}", notes)
                lines.append(f"[[{name}]]")
                # Nested tables (a `set`) are written inline, so the item stays one block.
                lines += [f"{sub} = {_inline(v)}" if _is_table(v) else _value_line(sub, v)
                          for sub, v in item.items()]
        else:
            lines += _comment(name, notes)
            lines.append(_value_line(name, value))
    return "\n".join(lines).strip("\n") + "\n"


def census_text(census: Any) -> str:
    """The census of a scenario as a plain-text table: what fixes each key a check can read.

    One row per key: the key, the value the scenario uses, what covers it (``text``, with the
    ``[[fixed]]`` entry and its section; ``assumption``, with its id; ``UNCOVERED``), the quote
    or the reading in force and what it cites, and the other readings the sensitivity pass
    tries.  A closing line counts the rows of each kind.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> from apfcheck.scenario.census import census
    >>> text = census_text(census(load_scenario("paper")))
    >>> [line for line in text.splitlines() if line.startswith("robots.count")]
    ... # doctest: +ELLIPSIS
    ["robots.count ... 5 ... text, fixed[0] §1.5 ... 'Number of robots (N): 5'  [-]"]
    >>> text.splitlines()[-1]
    'paper: 24 keys fixed by the text, 38 declared by assumptions, 0 uncovered.'
    """
    header = ("key", "value", "covered by", "quote / reading in force", "other readings")
    rows = []
    for r in census.rows:
        if r.value is None:
            value = "unset"
        elif isinstance(r.value, list) and r.value and all(isinstance(v, dict) for v in r.value):
            value = f"{len(r.value)} tables"
        else:
            value = _inline(r.value)
        if len(value) > 40:
            value = value[:37] + "..."
        kind = {"uncovered": "UNCOVERED", "text": f"text, {r.by}"}.get(r.kind, r.by)
        rows.append((r.key, value, kind, r.detail, ", ".join(r.readings) or "-"))
    widths = [max(len(row[i]) for row in [header, *rows]) for i in range(3)]
    lines = []
    for row in [header, *rows]:
        cells = [row[i].ljust(widths[i]) for i in range(3)]
        lines.append("  ".join([*cells, row[3], f"[{row[4]}]"]).rstrip())
    lines.insert(1, "-" * min(_WIDTH, len(lines[0])))
    c = census.counts()
    lines.append("")
    lines.append(f"{census.scenario}: {c['text']} keys fixed by the text, {c['assumption']} "
                 f"declared by assumptions, {c['uncovered']} uncovered.")
    return "\n".join(lines) + "\n"
