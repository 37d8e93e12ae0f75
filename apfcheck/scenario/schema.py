"""The scenario schema: every key's declaration (:class:`~apfcheck.scenario.model.Key`), read
off the model's fields, and what is generated from it.

Each TOML key is declared once, on the dataclass field that holds it (``model.key(...)``):
type, unit, range, default, converter, meaning and provenance.  This module walks those
declarations in the order of the model and renders them: the rows of docs/scenario.md
(:func:`doc_table`, :func:`render_doc`; a unit test holds the file to them), the notes of
``apfcheck scenario show --annotated`` (:func:`key_notes`), and the section table that
:mod:`apfcheck.scenario.tracing` records reads with (:data:`TRACED_SECTIONS`).  The
declarations are Python, so an installed wheel carries all of it; nothing here reads docs/.

Examples
--------
>>> k = declared()["sim.dt"]
>>> k.type, k.unit, k.range, k.provenance
('number', 'time', '> 0', 'assumption dynamics-dt')
>>> doc_row("potential.k_att")
'| `potential.k_att` | number | 1/time | > 0 | `1.0` | Attractive gain. |'
"""

from __future__ import annotations

import dataclasses
import re
import sys
from typing import Any

import tomli_w

from apfcheck.scenario import model as _m

__all__ = ["GROUPS", "TRACED_SECTIONS", "declared", "default_cell", "doc_row", "doc_table",
           "key_notes", "provenance", "render_doc"]

#: The prefix of a dotted key for the fields of each model class, grouped as docs/scenario.md
#: tables them: one table per group, in this order.  Top-level keys have the prefix ``""``.
GROUPS: tuple[tuple[str, tuple[tuple[type, str], ...]], ...] = (
    ("top level", ((_m.Scenario, ""), (_m.Assumption, "assumptions[]"), (_m.Fixed, "fixed[]"),
                   (_m.Variant, "variants[]"))),
    ("arena", ((_m.Arena, "arena"),)),
    ("potential", ((_m.Potential, "potential"),)),
    ("trees", ((_m.Tree, "trees[]"),)),
    ("fires", ((_m.Fire, "fires[]"),)),
    ("dock", ((_m.Dock, "dock"),)),
    ("robots", ((_m.Robots, "robots"),)),
    ("energy", ((_m.Energy, "energy"),)),
    ("fire", ((_m.FireRules, "fire"),)),
    ("sim", ((_m.Sim, "sim"),)),
    ("cbf", ((_m.Cbf, "cbf"),)),
    ("checks", ((_m.Checks, "checks"),)),
    ("lyapunov", ((_m.Lyapunov, "lyapunov[]"),)),
)

#: Scenario key of each model class whose reads :mod:`~apfcheck.scenario.tracing` records: a
#: section's fields are ``section.field``; a tree or fire is the layout key itself.
TRACED_SECTIONS: dict[type, str] = {
    **{cls: name for name, cls in _m.SECTIONS.items()},
    **{cls: name for name, cls in _m.LAYOUT.items()},
}

_HEADER = ("| key | type | unit | range | default | allowed values / meaning |\n"
           "|---|---|---|---|---|---|")


def _fields(group: str | None = None) -> list[tuple[str, dataclasses.Field]]:
    out = []
    for name, classes in GROUPS:
        if group is not None and name != group:
            continue
        for cls, prefix in classes:
            for f in dataclasses.fields(cls):
                if "key" in f.metadata:
                    out.append((f"{prefix}.{f.name}" if prefix else f.name, f))
    return out


def declared() -> dict[str, _m.Key]:
    """Every declared key, dotted as docs/scenario.md writes it (``trees[].center``), in the
    order of the model."""
    return {k: f.metadata["key"] for k, f in _fields()}


def provenance() -> dict[str, str]:
    """Per census key (:func:`~apfcheck.scenario.model.scenario_keys`), its declared provenance:
    the paper's section where the text fixes the ``paper`` preset's value, else the assumption
    that declares apfcheck's choice.  A layout key (``"trees"``) takes its tables' keys'.

    Examples
    --------
    >>> p = provenance()
    >>> p["robots.count"], p["robots.radius"], p["trees"]
    ('§1.5', 'assumption robot-radius', 'assumption tree-layout')
    """
    keys = declared()
    out = {}
    for k in _m.scenario_keys():
        found = {keys[d].provenance for d in keys if d == k or d.startswith(f"{k}[].")}
        out[k] = found.pop() if len(found) == 1 else "unsourced"
    return out


def _inline(value: Any) -> str:
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_inline(v) for v in value) + "]"
    return tomli_w.dumps({"v": value})[len("v = "):].rstrip("\n")


def default_cell(dotted: str) -> str:
    """The default cell of a key: ``required``, its default as a TOML literal in backticks, or
    the declared text where the default is no literal (``None``).

    Examples
    --------
    >>> default_cell("name"), default_cell("arena.bounds"), default_cell("robots.positions")
    ('required', '`[-1.0, 1.0, -1.0, 1.0]`', 'sampled')
    """
    f = dict(_fields())[dotted]
    k: _m.Key = f.metadata["key"]
    if k.default_text is not None:
        return k.default_text
    if f.default is dataclasses.MISSING:
        return "required"
    return f"`{_inline(f.default)}`"


def doc_row(dotted: str) -> str:
    """The docs/scenario.md table row of one key."""
    k = declared()[dotted]
    cells = (f"`{dotted}`", k.type, k.unit, k.range, default_cell(dotted), k.meaning)
    return "| " + " | ".join(cells) + " |"


def doc_table(group: str) -> str:
    """The docs/scenario.md table of one group of :data:`GROUPS`, header included."""
    return "\n".join([_HEADER, *(doc_row(k) for k, _ in _fields(group))])


def key_notes() -> dict[str, dict[str, str]]:
    """Per dotted key, the cells of its row: ``type``, ``unit``, ``range``, ``default`` and
    ``meaning`` (what ``scenario show --annotated`` writes above the key).

    Examples
    --------
    >>> key_notes()["sim.filter"]["default"]
    '`"none"`'
    """
    return {k: {"type": key.type, "unit": key.unit, "range": key.range,
                "default": default_cell(k), "meaning": key.meaning}
            for k, key in declared().items()}


_TABLE = re.compile(r"^\| key \| type \|.*\n\|---.*\n(?:\|.*\n?)*", re.M)
_FIRST_KEY = re.compile(r"^\|\s*`([A-Za-z0-9_.\[\]]+)`", re.M)


def _group_of(dotted: str) -> str:
    for name, classes in GROUPS:
        for _, prefix in classes:
            if (prefix and dotted.startswith(prefix + ".")) or (not prefix and "." not in dotted):
                return name
    raise KeyError(dotted)


def render_doc(text: str) -> str:
    """``text`` (docs/scenario.md) with every key table replaced by the one the declarations
    give; a table is recognised by its header and placed by its first key."""

    def table(m: re.Match[str]) -> str:
        first = _FIRST_KEY.search(m.group(0))
        if first is None:
            return m.group(0)
        tail = "\n" if m.group(0).endswith("\n") else ""
        return doc_table(_group_of(first.group(1))) + tail

    return _TABLE.sub(table, text)


def main(argv: list[str] | None = None) -> int:
    """``python -m apfcheck.scenario.schema FILE``: rewrite the key tables of FILE
    (docs/scenario.md) from the declarations."""
    args = sys.argv[1:] if argv is None else argv
    for path in args:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(render_doc(text))
    return 0


if __name__ == "__main__":  # pragma: no cover - a maintenance command
    raise SystemExit(main())
