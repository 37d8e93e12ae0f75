"""The HTML report: one self-contained ``report.html`` a reviewer reads first.

This module turns an :class:`~apfcheck.claims.AuditResult` (and the figures drawn for it) into
HTML through the jinja2 templates in ``templates/``, with autoescape on, so every user string
(scenario names, messages, witness fields) is rendered as text.  The page fetches nothing: CSS
is inline, figures are inline SVG, and a Content-Security-Policy forbids scripts and requests.
It must not compute anything about a claim, nor draw figures (``figures/`` does).
"""

from __future__ import annotations

import functools
import html
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import jinja2
from markupsafe import Markup

from apfcheck.claims.witness import to_jsonable
from apfcheck.report import common, robustness
from apfcheck.report.base import FigureRenderer

if TYPE_CHECKING:
    from apfcheck.claims import AuditResult, ClaimOutcome, Witness
    from apfcheck.report.figures import FigureSet, RenderedFigure
    from apfcheck.sweep.where import PhaseData

__all__ = ["HtmlRenderer", "html_section", "inline_svg", "where_page"]

_TEMPLATES = Path(__file__).with_name("templates")

#: What each verdict means, shown under the summary table (as in the README).
_LEGEND = (
    ("PROVED", "a symbolic identity or a certified interval computation shows the claim holds"),
    ("REFUTED", "a witness shows the claim fails, and an independent computation re-checks it"),
    ("NOT_REFUTED", "a search found no counterexample; the result states how much was searched"),
    ("INCONCLUSIVE", "a solver failed or time ran out; the result states the reason"),
    ("ERROR", "the check itself crashed: a bug in apfcheck or in a claim file"),
)

#: SVG constructs that could run code or fetch something; apfcheck's figures never hold them.
_UNSAFE_SVG = re.compile(
    r"<\s*(script|foreignObject|iframe|object|embed)\b|\son[a-z]+\s*=|javascript:"
    r"|(?:xlink:)?href\s*=\s*[\"'](?!#|data:image/)",
    re.IGNORECASE,
)


def inline_svg(svg: str, prefix: str) -> Markup:
    """Make a matplotlib SVG file safe to inline next to others in one HTML page.

    The XML prolog, comments and metadata are dropped; every ``id`` (and every reference to
    one) gets ``prefix`` so figures cannot capture each other's clip paths or glyphs; the
    SVG's own ``<style>`` is scoped to it, since in HTML a style element applies to the whole
    page.

    Parameters
    ----------
    svg
        SVG text as matplotlib writes it.
    prefix
        Safe id prefix (letters, digits, ``-``, ``_``, ``.``).

    Raises
    ------
    ValueError
        If the SVG holds a script, an event handler or a link to anything but itself or an
        inline image: it did not come from apfcheck's figures and must not be inlined.

    Examples
    --------
    >>> svg = '<?xml version="1.0"?><svg><defs><path id="a"/></defs><use xlink:href="#a"/></svg>'
    >>> str(inline_svg(svg, "f1"))
    '<svg id="f1-svg" role="img"><defs><path id="f1-a"/></defs><use xlink:href="#f1-a"/></svg>'
    """
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", prefix):
        raise ValueError(f"prefix must be letters, digits, '-', '_' or '.', got {prefix!r}")
    text = svg[svg.index("<svg"):] if "<svg" in svg else svg
    text = re.sub(r"<!--.*?-->", "", text, flags=re.S)
    text = re.sub(r"<metadata>.*?</metadata>\s*", "", text, flags=re.S)
    if _UNSAFE_SVG.search(text):
        raise ValueError("refusing to inline an SVG with scripts, handlers or external links")
    text = re.sub(r'\bid="([^"]+)"', rf'id="{prefix}-\1"', text)
    text = re.sub(r"url\(#([^)]+)\)", rf"url(#{prefix}-\1)", text)
    text = re.sub(r'((?:xlink:)?href)="#([^"]+)"', rf'\1="#{prefix}-\2"', text)
    text = re.sub(r"<style([^>]*)>\s*\*\s*\{", rf"<style\1>#{prefix}-svg *{{", text)
    text = re.sub(r"<svg\b", f'<svg id="{prefix}-svg" role="img"', text, count=1)
    return Markup(text.strip())


def html_section(items: Sequence[PhaseData]) -> str:
    """The "where it holds" section as an HTML fragment with the SVG inline.

    Titles and words are escaped as HTML text; the SVG escapes what it shows
    (:func:`apfcheck.report.where.svg`).
    """
    from apfcheck.report.where import LEGEND, svg

    parts = ['<section id="where-it-holds"><h2>Where it holds</h2>',
             f"<p>{html.escape(LEGEND)}.</p>"]
    for i, d in enumerate(items):
        parts += [f"<h3>{html.escape(d.title)}</h3>",
                  f'<figure>{svg(d, uid=str(i + 1))}</figure>', f"<p>{html.escape(d.words)}</p>"]
    parts.append("</section>")
    return "\n".join(parts)


def where_page(items: Sequence[PhaseData]) -> str:
    """``apfcheck where``'s ``where-it-holds.html``: :func:`html_section` as a page of its own."""
    return ("<!doctype html><html><head><meta charset=\"utf-8\"><title>Where it holds"
            "</title></head><body>" + html_section(items) + "</body></html>\n")


class HtmlRenderer(FigureRenderer):
    """Renders the audit as ``report.html``.

    :func:`~apfcheck.report.write_reports` passes the figures it drew; rendered on its own,
    the report says that figures were not drawn.

    Examples
    --------
    >>> from apfcheck.claims import AuditResult
    >>> audit = AuditResult("0.1.0", "quick", 1, ("<b>x</b>",), (), "2024-01-01T00:00:00+00:00")
    >>> page = HtmlRenderer().render(audit)
    >>> page.startswith("<!DOCTYPE html>"), "&lt;b&gt;x&lt;/b&gt;" in page, "<b>x" in page
    (True, True, False)
    """

    name = "html"
    filename = "report.html"

    def page(self, audit: AuditResult, figures_dir: str, figures: FigureSet | None,
             where: Sequence[PhaseData]) -> str:
        """The HTML page: every drawn figure and the "where" diagrams are inlined;
        ``figures_dir`` only names ``evidence["figures"]`` files that were not drawn."""
        where_html = None
        if where:
            # html_section escapes every text it shows and its SVG holds no script or link.
            where_html = Markup(html_section(list(where)))
        return _environment().get_template("report.html.j2").render(
            **_context(audit, figures, figures_dir), where_html=where_html
        )


@functools.lru_cache(maxsize=1)
def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(_TEMPLATES),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )


def _context(audit: AuditResult, figures: FigureSet | None, figures_dir: str) -> dict[str, Any]:
    scenario_anchor = _Anchors("scenario")
    figure_anchor = _Anchors("fig")
    figure_views = {}
    if figures is not None:
        for f in figures:
            figure_views[f.key] = _figure_view(f, figure_anchor.get(f.key))
    scenarios = [{"name": n, "anchor": scenario_anchor.get(n)} for n in audit.scenarios]
    claims = [_claim_view(audit, o, figures, figure_views, figures_dir) for o in audit.claims]
    summary_rows = []
    views_by_id = {}
    for outcome, view in zip(audit.claims, claims, strict=True):
        cells = []
        for name in audit.scenarios:
            result = outcome.result_for(name)
            if result is None:
                skipped = outcome.not_applicable_for(name)
                cells.append(None if skipped is None else {"na": skipped.reason})
                continue
            r_view = next(r for r in view["results"] if r["scenario"] == name)
            cells.append({
                "status": result.status.value,
                "corrected": None if result.corrected is None else result.corrected.status.value,
                "anchor": r_view["anchor"],
                "message": result.message,
                "robustness": r_view["robustness"],
            })
        summary_rows.append({"id": outcome.spec.id, "anchor": view["anchor"],
                             "source": outcome.spec.source, "cells": cells})
        views_by_id[outcome.spec.id] = summary_rows[-1]
    summary_groups = [{"kind": kind, "heading": heading, "meaning": meaning,
                       "rows": [views_by_id[o.spec.id] for o in outcomes]}
                      for kind, heading, meaning, outcomes in robustness.kind_groups(audit)]
    return {
        "scenario_names": ", ".join(audit.scenarios) or "none",
        "scenarios": scenarios,
        "counts": ", ".join(f"{n} {s}" for s, n in audit.summary().items() if n) or "none",
        "summary_rows": summary_rows,
        "summary_groups": summary_groups,
        "paper_refutations": robustness.paper_refutations_line(audit),
        "robustness_legend": robustness.ROBUSTNESS_LEGEND,
        "legend": _LEGEND,
        "claims": claims,
        "paper_vs_code": _paper_vs_code(audit),
        "figures_note": _figures_note(figures),
        "figure_groups": _figure_groups(audit, figures, figure_views),
        "scenario_sections": _scenario_sections(audit, scenario_anchor),
        "run_rows": [
            ("apfcheck", audit.apfcheck_version),
            ("profile", audit.profile),
            ("seed", str(audit.seed)),
            ("started (UTC)", audit.started_at or "not recorded (run with --timings)"),
            ("scenarios", ", ".join(audit.scenarios)),
            ("reproducible", common.REPRODUCIBLE_NOTE),
        ],
        "versions": list(audit.versions.items()) or [("libraries", "not recorded")],
        "version": audit.apfcheck_version,
        "profile": audit.profile,
        "seed": audit.seed,
        "started": audit.started_at,
        "incomplete": None if audit.complete else (
            audit.incomplete_reason or "the run stopped early"),
    }


def _claim_view(audit: AuditResult, outcome: ClaimOutcome, figures: FigureSet | None,
                figure_views: Mapping[str, dict[str, Any]], figures_dir: str) -> dict[str, Any]:
    anchor = common.anchor_id("claim", outcome.spec.id)
    results = []
    for result in outcome.results:
        view = _outcome_view(result, figure_views, figures_dir)
        view.update({
            "scenario": result.scenario,
            "anchor": common.anchor_id(anchor, result.scenario),
            "duration": None if result.duration_s is None else f"{result.duration_s:.2f}",
            "reproduce": common.reproduce_command(audit, outcome, result),
            "corrected": None,
            "counterexamples": [],
            "robustness": robustness.robustness_view(result),
        })
        if result.corrected is not None:
            view["corrected"] = {"statement": result.corrected.statement,
                                 **_outcome_view(result.corrected, figure_views, figures_dir)}
        if figures is not None:
            view["counterexamples"] = [figure_views[f.key] for f in
                                       figures.for_claim(outcome.spec.id, result.scenario)]
        results.append(view)
    return {"id": outcome.spec.id, "anchor": anchor, "source": outcome.spec.source,
            "statement": outcome.spec.statement, "claims_path": outcome.claims_path,
            "results": results,
            "not_applicable": [{"scenario": n.scenario, "reason": n.reason}
                               for n in outcome.not_applicable]}


def _outcome_view(result: Any, figure_views: Mapping[str, dict[str, Any]],
                  figures_dir: str) -> dict[str, Any]:
    """Status, message, witness, re-check and evidence of a result or a corrected result."""
    check = result.revalidation
    return {
        "status": result.status.value,
        "message": result.message,
        "witness": None if result.witness is None else _witness_view(result.witness),
        "revalidation": None if check is None else check.to_json_dict(),
        "evidence": _evidence_view(result.evidence, figure_views, figures_dir),
    }


def _witness_view(witness: Witness) -> dict[str, Any]:
    data = dict(witness.data)
    table = None
    rows = data.get("rows")
    if witness.kind == "comparison" and common.is_row_list(rows):
        data.pop("rows")
        columns = list(dict.fromkeys(k for row in rows for k in row))
        table = {"columns": columns,
                 "rows": [[common.compact(row.get(c, "")) for c in columns] for row in rows]}
    return {"kind": witness.kind, "table": table, "fields": _fields(data)}


def _fields(data: Mapping[str, Any]) -> list[dict[str, Any]]:
    out = []
    for key, value in common.flatten(data):
        text = common.compact(value)
        if common.is_long(text):
            text = common.pretty(value)
            out.append({"key": key, "text": text, "long": True,
                        "lines": text.count("\n") + 1})
        else:
            out.append({"key": key, "text": text, "long": False, "lines": 1})
    return out


def _evidence_view(evidence: Mapping[str, Any], figure_views: Mapping[str, dict[str, Any]],
                   figures_dir: str) -> list[dict[str, Any]]:
    by_file = {f"{key}.svg": view for key, view in figure_views.items()}
    items = []
    for key, value in evidence.items():
        if key == "figures" and isinstance(value, list | tuple):
            for name in map(str, value):
                view = by_file.get(name)
                items.append({"key": key, "form": "figure",
                              "text": view["title"] if view else f"{figures_dir}/{name}",
                              "anchor": view["anchor"] if view else None})
            continue
        if key == "traceback" and isinstance(value, list | tuple):
            items.append({"key": key, "form": "block", "text": "\n".join(map(str, value))})
            continue
        text = common.compact(value)
        if isinstance(value, str) and "\n" not in value:
            items.append({"key": key, "form": "prose", "text": value})
        elif common.is_long(text):
            items.append({"key": key, "form": "block", "text": common.pretty(to_jsonable(value))})
        else:
            items.append({"key": key, "form": "code", "text": text})
    return items


def _paper_vs_code(audit: AuditResult) -> dict[str, Any] | None:
    found = common.paper_vs_code_rows(audit)
    if found is None:
        return None
    scenario, rows = found
    anchor = common.anchor_id(common.anchor_id("claim", "paper-vs-code"), scenario)
    return {
        "scenario": scenario,
        "anchor": anchor,
        "rows": [{key: common.compact(r.get(key, "")) for key in ("aspect", "paper", "paper_code")}
                 for r in rows],
    }


def _figure_view(figure: RenderedFigure, anchor: str) -> dict[str, Any]:
    return {
        "key": figure.key,
        "anchor": anchor,
        "title": figure.title,
        "caption": figure.caption,
        "unavailable": figure.unavailable,
        "svg": None if figure.svg is None else inline_svg(figure.svg, anchor),
    }


def _figures_note(figures: FigureSet | None) -> str | None:
    if figures is None:
        return ("Figures were not drawn for this rendering (the report was rendered without "
                "write_reports).")
    return None


def _figure_groups(audit: AuditResult, figures: FigureSet | None,
                   views: Mapping[str, dict[str, Any]]) -> list[dict[str, Any]]:
    if figures is None:
        return []
    groups = []
    for name in audit.scenarios:
        members = [views[f.key] for f in figures.for_scenario(name)]
        groups.append({
            "scenario": name,
            "anchor": common.anchor_id("figures", name),
            "drawn": [v for v in members if v["svg"] is not None],
            "missing": [v for v in members if v["svg"] is None],
        })
    return groups


def _scenario_sections(audit: AuditResult, anchors: _Anchors) -> list[dict[str, Any]]:
    sections = []
    for name in audit.scenarios:
        info = audit.scenario_info.get(name) or {}
        sections.append({
            "name": name,
            "anchor": anchors.get(name),
            "description": info.get("description") or "",
            "assumptions": [robustness.assumption_view(a) for a in info.get("assumptions") or ()],
            "toml": info.get("toml") or "",
            "origin": _origin(info),
            "census": robustness.census_line(info),
        })
    return sections


def _origin(info: Mapping[str, Any]) -> str:
    # From the loader's identity, never the name: a file named "paper" is not the preset.
    if info.get("preset"):
        return f"The shipped preset {info['preset']}."
    if info.get("file"):
        return f"Scenario file {info['file']} (not a shipped preset)."
    return ""


class _Anchors:
    """Unique fragment ids for user-named things (two names may map to the same safe id)."""

    def __init__(self, prefix: str) -> None:
        self._prefix = prefix
        self._ids: dict[str, str] = {}

    def get(self, name: str) -> str:
        if name not in self._ids:
            base = common.anchor_id(self._prefix, name)
            candidate, n = base, 2
            while candidate in self._ids.values():
                candidate, n = f"{base}-{n}", n + 1
            self._ids[name] = candidate
        return self._ids[name]
