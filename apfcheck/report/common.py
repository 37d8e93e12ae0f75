"""Format-independent pieces of a report: reproduce commands, value text, paper-vs-code rows.

This module owns what the Markdown and HTML reports must say identically (so they cannot drift
apart): the command that reproduces a result, the one-line text of a value, the flattening of
nested witness fields and the rows of the paper-vs-code table.  It must not escape anything
for a particular format; each renderer does its own escaping.
"""

from __future__ import annotations

import json
import re
import shlex
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from apfcheck.claims.witness import to_jsonable

if TYPE_CHECKING:
    from apfcheck.claims import AuditResult, ClaimOutcome, ClaimResult

__all__ = [
    "INLINE_MAX",
    "PAPER_VS_CODE_ID",
    "REPRODUCIBLE_NOTE",
    "anchor_id",
    "compact",
    "flatten",
    "is_long",
    "is_row_list",
    "paper_vs_code_rows",
    "pretty",
    "reproduce_command",
]

#: Longest value shown inline; longer ones go into a block of their own.
INLINE_MAX = 80

#: What the report's bytes are reproducible for (its run table says it).
REPRODUCIBLE_NOTE = ("the same bytes for the same seed with these library versions (the lock "
                     "constraints.txt of an apfcheck checkout) on the same kind of CPU; another "
                     "CPU or a patch release can move the last digits of floats, and chaotic "
                     "simulated figures with them")

#: Id of the claim whose witness rows form the paper-vs-code table.
PAPER_VS_CODE_ID = "paper-vs-code"


def compact(value: Any) -> str:
    """One-line text of a JSON-able value: strings as they are, the rest as compact JSON.

    Examples
    --------
    >>> compact({"x": (1, 2.5)}), compact("text")
    ('{"x": [1, 2.5]}', 'text')
    """
    value = to_jsonable(value)
    if isinstance(value, str):
        return value
    return json.dumps(value, ensure_ascii=False, separators=(", ", ": "))


def pretty(value: Any) -> str:
    """Multi-line text of a value: strings as they are, the rest as indented JSON."""
    if isinstance(value, str):
        return value
    return json.dumps(to_jsonable(value), ensure_ascii=False, indent=2)


def is_long(text: str) -> bool:
    """Whether ``text`` is too long or has too many lines to show inline."""
    return len(text) > INLINE_MAX or "\n" in text


def flatten(fields: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    """Nested mappings become dotted rows (``variables.rho``), which read better than JSON.

    Examples
    --------
    >>> flatten({"at": {"rho": 0.19, "grad": {"x": -1}}, "step": 3})
    [('at.rho', 0.19), ('at.grad.x', -1), ('step', 3)]
    """
    out: list[tuple[str, Any]] = []
    for key, value in fields.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            out.extend(flatten(value, f"{name}."))
        else:
            out.append((name, value))
    return out


def is_row_list(rows: object) -> bool:
    """Whether ``rows`` is a non-empty list of mappings (a table)."""
    return isinstance(rows, list | tuple) and bool(rows) and all(
        isinstance(r, Mapping) for r in rows
    )


def anchor_id(prefix: str, name: str) -> str:
    """A fragment id for ``name`` made of safe characters only (the name is user text).

    Examples
    --------
    >>> anchor_id("claim", "eq7.repulsive-gradient")
    'claim-eq7.repulsive-gradient'
    >>> anchor_id("scenario", "<script>alert(1)</script>")
    'scenario--script-alert-1---script-'
    """
    return f"{prefix}-" + re.sub(r"[^A-Za-z0-9_.-]", "-", name)


def paper_vs_code_rows(audit: AuditResult) -> tuple[str, list[Mapping[str, Any]]] | None:
    """The rows of the ``paper-vs-code`` claim's comparison witness, and its scenario.

    Returns
    -------
    tuple or None
        ``(scenario, rows)`` with rows holding ``aspect``, ``paper`` and ``paper_code``; None
        when the claim did not run or found no difference (no witness).
    """
    for outcome in audit.claims:
        if outcome.spec.id != PAPER_VS_CODE_ID:
            continue
        for result in outcome.results:
            witness = result.witness
            if witness is not None and witness.kind == "comparison":
                rows = witness.data.get("rows")
                if is_row_list(rows):
                    return result.scenario, list(rows)
    return None


def reproduce_command(audit: AuditResult, outcome: ClaimOutcome, result: ClaimResult) -> str:
    """The shell command that re-runs one claim on one scenario with this run's settings.

    A shipped preset (as the loader identified it, never by its name) is named as such; a
    scenario read from a file is given by that file's path; any other scenario is named
    ``<name>.toml``, with a comment saying where its TOML is in the report.
    """
    info = audit.scenario_info.get(result.scenario, {})
    if info.get("preset"):
        scenario = str(info["preset"])
    elif info.get("file"):
        scenario = str(info["file"])
    else:
        scenario = f"{result.scenario}.toml"
    args = ["apfcheck", "verify", "--scenario", scenario, "--claims-id", outcome.spec.id]
    if outcome.claims_path is not None:
        args += ["--claims", outcome.claims_path]
    args += ["--profile", audit.profile]
    if audit.seed != _profile_seed(audit.profile):
        args += ["--seed", str(audit.seed)]
    command = shlex.join(args)
    if not info.get("preset") and not info.get("file"):
        command += (
            f"\n# {scenario}: the scenario TOML under 'Scenario assumptions' below"
        )
    return command


def _profile_seed(profile: str) -> int | None:
    from apfcheck.settings import PROFILES

    settings = PROFILES.get(profile)
    return None if settings is None else settings.seed
