"""What the reports say about robustness and claim kinds, shared by Markdown and HTML.

This module turns the ``robustness`` of a result and the ``kind`` of a claim into the words and
groups both reports show, so the two cannot drift apart.  It computes nothing about a claim
(everything comes from the audit) and renders no markup.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from apfcheck.claims import AuditResult, ClaimOutcome, ClaimResult

__all__ = [
    "KIND_GROUPS",
    "ROBUSTNESS_LEGEND",
    "assumption_view",
    "census_line",
    "kind_groups",
    "paper_refutations_line",
    "robustness_view",
]

#: The summary's groups, in order: claim kind and heading.
KIND_GROUPS = (
    ("paper", "The paper's claims",
     "what the paper states, checked in its own scope"),
    ("finding", "apfcheck's findings",
     "properties the paper never states, found and checked by apfcheck"),
)

#: Robustness badge, label and meaning, in the order the legend shows them.
ROBUSTNESS_LEGEND = (
    ("robust", "robust",
     "the verdict is the same under every other reading of every assumption the check reads "
     "(or the check reads none that has other readings)"),
    ("reading-dependent", "reading-dependent",
     "another reading of an assumption the check reads gives another verdict; the readings "
     "are listed with the result"),
    ("not-assessed", "not assessed",
     "a re-run under some reading was not made or did not conclude (run budget, time limit, "
     "error); the reason is given"),
)
_LABELS = {key: label for key, label, _ in ROBUSTNESS_LEGEND}


def robustness_view(result: ClaimResult) -> dict[str, Any]:
    """The robustness of ``result`` as plain data for a report.

    Returns
    -------
    dict
        ``status`` (``robust`` | ``reading-dependent`` | ``not-assessed``), ``label``,
        ``reason``, ``touched`` (assumption ids), ``rows`` (one per reading tried: assumption,
        reading, status, corrected, note, changed) and ``changed`` (the rows whose verdict
        differs, as ``"assumption=reading → STATUS"``), ``not_assessed_note`` (``"2 re-runs not
        assessed"`` when a result labelled otherwise has re-runs without a verdict, else empty)
        and ``undeclared`` (keys the check read that the census leaves uncovered).
    """
    r = result.robustness
    if r is None:
        return {"status": "not-assessed", "label": _LABELS["not-assessed"],
                "reason": "not assessed by this run", "touched": [], "rows": [], "changed": [],
                "not_assessed_note": "", "undeclared": []}
    changed = {(o.assumption, o.reading) for o in r.changed}
    failed = len(r.failed)
    rows = [{"assumption": o.assumption, "reading": o.reading, "status": o.status,
             "corrected": o.corrected or "", "note": o.note,
             "changed": (o.assumption, o.reading) in changed} for o in r.readings]
    # A reading-dependent (or robust) label must not hide re-runs that gave no verdict.
    note = (f"{failed} re-run{'s' * (failed != 1)} not assessed"
            if failed and r.status != "not-assessed" else "")
    return {"status": r.status, "label": _LABELS[r.status], "reason": r.reason,
            "touched": list(r.touched), "rows": rows,
            "changed": [f"{o.assumption}={o.reading} → {o.status}" for o in r.changed],
            "not_assessed_note": note, "undeclared": list(r.undeclared)}


def kind_groups(audit: AuditResult) -> list[tuple[str, str, str, list[ClaimOutcome]]]:
    """The claims split by kind: ``(kind, heading, meaning, outcomes)``, empty groups dropped."""
    groups = []
    for kind, heading, meaning in KIND_GROUPS:
        members = [o for o in audit.claims if o.spec.kind == kind]
        if members:
            groups.append((kind, heading, meaning, members))
    return groups


def paper_refutations_line(audit: AuditResult) -> str:
    """One sentence counting the refuted claims of the paper, each claim once, by robustness.

    A claim refuted on several scenarios counts once (its best robustness); the counts per
    scenario follow, then the re-runs behind the refutations that gave no verdict (an ERROR
    among them), whatever the results' own labels.

    Examples
    --------
    >>> from apfcheck.claims import AuditResult
    >>> print(paper_refutations_line(AuditResult("0.1.0", "quick", 1, ("paper",), (), "")))
    0 claims of the paper refuted, each counted once however many scenarios refute it: \
0 robust, 0 reading-dependent, 0 not assessed.
    """
    c = audit.paper_refutations()
    n = c["claims"]
    line = (f"{n} claim{'s' * (n != 1)} of the paper refuted, each counted once however many "
            f"scenarios refute it: {c['robust']} robust, {c['reading-dependent']} "
            f"reading-dependent, {c['not-assessed']} not assessed")
    per = [f"{name} {row['robust']} robust of {row['claims']}"
           for name, row in c["by_scenario"].items() if row["claims"]]
    if len(per) > 1 or (per and len(c["by_scenario"]) > 1):
        line += f" (by scenario: {', '.join(per)})"
    line += "."
    reruns = c["reruns"]
    if reruns["total"]:
        line += (f" {reruns['not_assessed']} of the {reruns['total']} re-runs behind them "
                 f"gave no verdict ({reruns['error']} ended in ERROR).")
    return line


def assumption_view(info: Any) -> dict[str, Any]:
    """An assumption of ``scenario_info`` as ``{id, text, declares, readings: [{name, sets,
    cites}]}`` (``declares``: the keys it declares without varying them).

    ``sets`` is the reading's overrides as one line (``sim.idle = "avoid"``).
    """
    if not isinstance(info, Mapping):  # an older audit: plain text
        return {"id": "", "text": str(info), "readings": []}
    readings = []
    for r in info.get("readings") or ():
        keys = ", ".join(f"{k} = {_toml_value(v)}" for k, v in (r.get("set") or {}).items())
        readings.append({"name": str(r.get("name", "")), "sets": keys,
                         "cites": str(r.get("cites", "") or "")})
    return {"id": str(info.get("id", "")), "text": str(info.get("text", "")),
            "readings": readings, "declares": [str(k) for k in info.get("keys") or ()]}


def census_line(info: Any) -> str:
    """One sentence counting a scenario's census (``scenario_info[name]["census"]``), or ""
    when the audit recorded none.

    Examples
    --------
    >>> census_line({"census": {"counts": {"text": 2, "assumption": 3, "uncovered": 1},
    ...                         "rows": [{"key": "sim.dt", "kind": "uncovered"}]}})
    'Census: 2 keys fixed by the text, 3 declared by assumptions, 1 uncovered (sim.dt).'
    """
    c = info.get("census") if isinstance(info, Mapping) else None
    if not isinstance(c, Mapping) or not isinstance(c.get("counts"), Mapping):
        return ""
    n = c["counts"]
    gaps = [str(r.get("key")) for r in c.get("rows") or () if r.get("kind") == "uncovered"]
    tail = f" ({', '.join(gaps)})" if gaps else ""
    return (f"Census: {n.get('text', 0)} keys fixed by the text, {n.get('assumption', 0)} "
            f"declared by assumptions, {n.get('uncovered', 0)} uncovered{tail}.")


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    return repr(value)
