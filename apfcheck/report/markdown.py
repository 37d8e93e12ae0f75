"""The Markdown report: summary table, one section per claim, paper vs code, figures,
scenario assumptions; it mirrors ``report.html``.

This module turns an :class:`~apfcheck.claims.AuditResult` into GitHub-flavoured Markdown
text, with the figures as files under ``figures/``.  It must not compute anything about a
claim (everything it shows is in the audit) and must not draw figures.
"""

from __future__ import annotations

import html
import json
import re
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from apfcheck.claims.witness import to_jsonable
from apfcheck.report import common, robustness
from apfcheck.report.base import FigureRenderer

if TYPE_CHECKING:
    from apfcheck.claims import AuditResult, ClaimOutcome, ClaimResult, Witness
    from apfcheck.claims.runner import CorrectedResult
    from apfcheck.claims.witness import RecheckResult
    from apfcheck.report.figures import FigureSet
    from apfcheck.sweep.where import PhaseData

__all__ = ["MarkdownRenderer", "code_span", "escape_cell", "escape_text", "markdown_section",
           "where_file"]

#: Longest value shown inline; longer ones go into a code block under the table.
_INLINE_MAX = common.INLINE_MAX
_NOT_APPLICABLE = "n/a"


#: Characters that start inline syntax anywhere in a line: links and images (``[``, ``]``),
#: code spans (a backtick), strike-through (``~``) and the backslash itself.  Each is
#: backslash-escaped, which CommonMark renders as the character.  ``<`` and ``&`` (raw HTML,
#: autolinks, entities) become entities instead.  Emphasis (``*``, ``_``) is left alone: it
#: can change how text looks, never what it links to or where a block ends.
_INLINE_SPECIALS = re.compile(r"([\\`\[\]~])")
#: What opens a heading, list item or thematic break at the start of a block.
_BLOCK_START = re.compile(
    r"#{1,6}(?=[ \t]|$)"                     # ATX heading
    r"|[-+*](?=[ \t]|$)"                     # bullet list item
    r"|([-*_])(?:[ \t]*\1){2,}[ \t]*$"       # thematic break
)
_ORDERED_START = re.compile(r"^(\d{1,9})([.)])(?=[ \t]|$)")
#: The line breaks of CommonMark and those Python's ``splitlines`` knows.
_LINE_BREAKS = re.compile(r"[\r\n\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029]+")
#: GFM links bare ``scheme://`` and ``www.`` text; an entity for the ``:`` or ``.`` keeps
#: the text as it reads and breaks the pattern.
_BARE_LINK = re.compile(r"(?i)(:)(?=//)|(?<![a-z0-9])(www)(\.)")
#: Names that are safe as a figure file path in a Markdown image.
_SAFE_FILE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*\.(svg|png)")


def where_file(index: int) -> str:
    """File name (under ``figures/``) of the ``index``-th "where it holds" diagram.

    Examples
    --------
    >>> where_file(0)
    'where-1.svg'
    """
    return f"where-{index + 1}.svg"


def markdown_section(items: Sequence[tuple[PhaseData, str | None]]) -> str:
    """``## Where it holds`` with one sub-section per diagram; ``svg_path`` links the figure.

    Titles and words are escaped as Markdown text (a scenario name from a file cannot inject
    a link or a heading).

    Examples
    --------
    >>> from apfcheck.sweep.where import PhaseData
    >>> d = PhaseData("t", "k_rep", None, (0.0, 1.0), (0.0, 1.0), (), (), None, "words")
    >>> print(markdown_section([(d, None)]).splitlines()[0])
    ## Where it holds
    """
    from apfcheck.report.where import LEGEND

    lines = ["## Where it holds", "", LEGEND + ".", ""]
    for d, path in items:
        title = escape_text(d.title)
        lines += [f"### {title}", ""]
        if path:
            lines += [f"![{title}]({path})", ""]
        lines += [escape_text(d.words), ""]
    return "\n".join(lines)


def _one_line(text: object) -> str:
    return _LINE_BREAKS.sub(" ", str(text))


def escape_text(text: str) -> str:
    """Escape ``text`` for one line of Markdown prose, so that it renders as that text.

    No raw HTML, link, image, autolink, code span or strike-through survives (``<`` and ``&``
    become entities, the other markers are backslash-escaped); line breaks become spaces, so
    no heading, table or fence can start inside the text; and a leading ``#``, list, quote
    or rule marker is escaped, so the text cannot open one where it starts a block.

    Examples
    --------
    >>> escape_text("U < 0 & <b>")
    'U &lt; 0 &amp; &lt;b&gt;'
    >>> escape_text("[x](javascript:alert(1))\\n# h")
    '\\\\[x\\\\](javascript:alert(1)) # h'
    >>> escape_text("- see https://example.org")
    '\\\\- see https&#58;//example.org'
    """
    out = html.escape(_one_line(text), quote=False)
    out = _INLINE_SPECIALS.sub(r"\\\1", out)
    out = _BARE_LINK.sub(lambda m: "&#58;" if m.group(1) else f"{m.group(2)}&#46;", out)
    out = out.lstrip(" \t")
    out = _ORDERED_START.sub(r"\1\\\2", out, count=1)
    return "\\" + out if _BLOCK_START.match(out) else out


def escape_cell(text: str) -> str:
    """Escape ``text`` for a Markdown table cell: as :func:`escape_text`, plus pipes; line
    breaks become ``<br>``.

    Examples
    --------
    >>> escape_cell("a | b\\nc")
    'a \\\\| b<br>c'
    """
    lines = [escape_text(part) for part in _LINE_BREAKS.split(str(text))]
    return "<br>".join(lines).replace("|", "\\|")


def code_span(text: str, *, in_table: bool = False) -> str:
    """Return ``text`` as one inline code span, whatever backticks it holds.

    Line breaks become spaces (a code span is one line here).

    Parameters
    ----------
    text
        The text.
    in_table
        Escape pipes, which end a table cell even inside a code span.

    Examples
    --------
    >>> code_span("a`b")
    '``a`b``'
    >>> code_span("")
    '` `'
    """
    text = _one_line(text)
    body = text.replace("|", "\\|") if in_table else text
    if not text.strip(" "):
        # All spaces are kept as they are; an empty span would be a bare pair of backticks,
        # which could pair with a later backtick in the line.
        return f"`{body or ' '}`"
    longest = max((len(m) for m in re.findall(r"`+", text)), default=0)
    fence = "`" * (longest + 1)
    # One space each side is stripped when both ends have one: pad to keep the text whole.
    pad = " " if (text[0] == "`" or text[-1] == "`"
                  or (text[0] == " " and text[-1] == " ")) else ""
    return f"{fence}{pad}{body}{pad}{fence}"


def _frag(name: str) -> str:
    """A link fragment made of safe characters only (claim ids are user text)."""
    return re.sub(r"[^A-Za-z0-9_.-]", "-", name)


def _image(title: str, figures_dir: str, name: str) -> str:
    if not _SAFE_FILE.fullmatch(name):
        return f"(figure with an unsafe file name, not shown: {code_span(name)})"
    return f"![{escape_text(title)}]({figures_dir}/{name})"


def _code_block(text: str, lang: str = "") -> str:
    longest = max((len(m) for m in re.findall(r"`+", text)), default=0)
    fence = "`" * max(3, longest + 1)
    return f"{fence}{lang}\n{text.rstrip()}\n{fence}"


def _status(status: Any) -> str:
    return f"**{getattr(status, 'value', status)}**"


class MarkdownRenderer(FigureRenderer):
    """Renders the audit as ``report.md``.

    Examples
    --------
    >>> from apfcheck.claims import AuditResult
    >>> audit = AuditResult("0.1.0", "quick", 1, ("paper",), (), "2024-01-01T00:00:00+00:00")
    >>> MarkdownRenderer().render(audit).splitlines()[0]
    '# apfcheck audit'
    """

    name = "md"
    filename = "report.md"

    def page(self, audit: AuditResult, figures_dir: str, figures: FigureSet | None,
             where: Sequence[PhaseData]) -> str:
        """The Markdown text: drawn figures, an ``evidence["figures"]`` list and the "where"
        diagrams (``where-N.svg``) are shown as images from ``figures_dir``."""
        parts = [
            "# apfcheck audit",
            _incomplete_note(audit),
            self._run_info(audit),
            "## Summary",
            self._summary(audit),
            "## Claims",
        ]
        if not audit.claims:
            parts.append("No claims were collected.")
        for outcome in audit.claims:
            parts.append(self._claim_section(audit, outcome, figures_dir, figures))
        parts.append("## Paper vs code")
        parts.append(self._paper_vs_code(audit))
        if where:
            parts.append(markdown_section(
                [(d, f"{figures_dir}/{where_file(i)}") for i, d in enumerate(where)]).rstrip())
        parts.append("## Figures")
        parts.append(self._figures_section(audit, figures, figures_dir))
        parts.append("## Scenario assumptions")
        parts.append(self._assumptions(audit))
        return "\n\n".join(p for p in parts if p) + "\n"

    # -- run information and summary ------------------------------------------------------

    def _run_info(self, audit: AuditResult) -> str:
        libraries = ", ".join(f"{k} {v}" for k, v in audit.versions.items())
        rows = [
            ("apfcheck", audit.apfcheck_version),
            ("profile", audit.profile),
            ("seed", str(audit.seed)),
            ("started (UTC)", audit.started_at or "not recorded (run with --timings)"),
            ("scenarios", ", ".join(audit.scenarios)),
            ("libraries", libraries or "not recorded"),
            ("reproducible", common.REPRODUCIBLE_NOTE),
        ]
        return _table(("run", ""), [(escape_cell(k), escape_cell(v)) for k, v in rows])

    def _summary(self, audit: AuditResult) -> str:
        counts = ", ".join(f"{n} {status}" for status, n in audit.summary().items() if n)
        header = ("claim", "source", *(escape_cell(name) for name in audit.scenarios))
        lines = [f"Results, one per claim and scenario: {counts or 'none'}.",
                 robustness.paper_refutations_line(audit)]
        for _, heading, meaning, outcomes in robustness.kind_groups(audit):
            rows = []
            for outcome in outcomes:
                cells = [
                    f"[{escape_cell(outcome.spec.id)}](#{_frag(outcome.spec.id)})",
                    escape_cell(outcome.spec.source),
                ]
                for name in audit.scenarios:
                    result = outcome.result_for(name)
                    if result is not None:
                        cells.append(f"{_status(result.status)} · {_badge(result)}")
                        continue
                    skipped = outcome.not_applicable_for(name)
                    cells.append("—" if skipped is None
                                 else f"{_NOT_APPLICABLE}: {escape_cell(skipped.reason)}")
                rows.append(cells)
            lines.append(f"### {escape_text(heading)}\n\n{escape_text(meaning.capitalize())}.")
            lines.append(_table(header, rows))
        if audit.claims:
            lines.append(f"{_NOT_APPLICABLE}: the claim does not apply to that scenario; the "
                         "cell says which need the scenario's content lacks, or which premise "
                         "of the statement fails there. After each "
                         "verdict, its robustness to the other readings of the assumptions its "
                         "check reads:\n\n"
                         + "\n".join(f"- *{label}*: {escape_text(meaning)}"
                                     for _, label, meaning in robustness.ROBUSTNESS_LEGEND))
        return "\n\n".join(lines)

    # -- one claim --------------------------------------------------------------------------

    def _claim_section(self, audit: AuditResult, outcome: ClaimOutcome, figures_dir: str,
                       figures: FigureSet | None = None) -> str:
        spec = outcome.spec
        parts = [
            f'<a id="{_frag(spec.id)}"></a>\n\n### {escape_text(spec.id)}',
            f"- **Source:** {escape_text(spec.source)}\n"
            f"- **Statement:** {escape_text(spec.statement)}",
        ]
        if outcome.claims_path is not None:
            parts[-1] += f"\n- **Claim file:** {code_span(outcome.claims_path)}"
        if not outcome.results:
            parts.append("This claim applies to none of the scenarios of this run.")
        for result in outcome.results:
            parts.append(self._result(audit, outcome, result, figures_dir, figures))
        for skipped in outcome.not_applicable:
            parts.append(f"#### {escape_text(skipped.scenario)}: {_NOT_APPLICABLE}\n\n"
                         f"Not applicable: {escape_text(skipped.reason)}.")
        return "\n\n".join(parts)

    def _result(
        self, audit: AuditResult, outcome: ClaimOutcome, result: ClaimResult, figures_dir: str,
        figures: FigureSet | None = None,
    ) -> str:
        parts = [
            f"#### {escape_text(result.scenario)}: {_status(result.status)}",
            escape_text(result.message),
        ]
        parts.append(_robustness(result))
        if result.witness is not None:
            parts.append(_witness(result.witness))
        if result.revalidation is not None:
            parts.append(_revalidation(result.revalidation))
        if result.corrected is not None:
            parts.append(self._corrected(result.corrected, figures_dir))
        if result.evidence:
            parts.append(_evidence(result.evidence, figures_dir))
        if figures is not None:
            links = [f"[{escape_text(f.title)}](#{common.anchor_id('fig', f.key)})"
                     for f in figures.for_claim(outcome.spec.id, result.scenario)]
            if links:
                parts.append("**Counterexample figures:** " + ", ".join(links))
        if result.duration_s is not None:
            parts.append(f"Duration: {result.duration_s:.2f} s")
        parts.append("Reproduce:\n\n" + _code_block(_reproduce(audit, outcome, result), "sh"))
        return "\n\n".join(parts)

    def _corrected(self, corrected: CorrectedResult, figures_dir: str) -> str:
        parts = [
            f"**Corrected statement:** {escape_text(corrected.statement)} → "
            f"{_status(corrected.status)}: {escape_text(corrected.message)}"
        ]
        if corrected.witness is not None:
            parts.append(_witness(corrected.witness))
        if corrected.revalidation is not None:
            parts.append(_revalidation(corrected.revalidation))
        if corrected.evidence:
            parts.append(_evidence(corrected.evidence, figures_dir))
        # A block quote, so it reads as one unit that belongs to the result above it.
        text = "\n\n".join(parts)
        return "\n".join(f"> {line}" if line else ">" for line in text.splitlines())

    # -- paper vs code and figures --------------------------------------------------------

    def _paper_vs_code(self, audit: AuditResult) -> str:
        found = common.paper_vs_code_rows(audit)
        if found is None:
            return ("Not available: the `paper-vs-code` claim did not run in this audit or "
                    "found no difference.")
        scenario, rows = found
        intro = (f"Where the paper's text and the authors' published script disagree, from the "
                 f"witness of [`paper-vs-code`](#paper-vs-code) on {escape_text(scenario)}.")
        body = _table(
            ("aspect", "paper (text)", "paper-code (script)"),
            [(escape_cell(common.compact(r.get("aspect", ""))),
              code_span(common.compact(r.get("paper", "")), in_table=True),
              code_span(common.compact(r.get("paper_code", "")), in_table=True)) for r in rows],
        )
        return f"{intro}\n\n{body}"

    def _figures_section(self, audit: AuditResult, figures: FigureSet | None,
                         figures_dir: str) -> str:
        if figures is None:
            return ("Figures were not drawn for this report (an incomplete run, or a "
                    "rendering without write_reports).")
        parts = []
        for name in audit.scenarios:
            members = figures.for_scenario(name)
            section = [f"### Figures: {escape_text(name)}"]
            missing = [f for f in members if f.svg is None]
            if missing:
                section.append("Not available in this run:\n\n" + "\n".join(
                    f'- <a id="{common.anchor_id("fig", f.key)}"></a>{escape_text(f.title)}: '
                    f"{escape_text(f.unavailable or '')}" for f in missing))
            for f in members:
                if f.svg is None:
                    continue
                section.append(
                    f'<a id="{common.anchor_id("fig", f.key)}"></a>\n\n'
                    f"{_image(f.title, figures_dir, f.filename)}\n\n"
                    f"*{escape_text(f.title)}.* {escape_text(f.caption)}"
                )
            parts.append("\n\n".join(section))
        return "\n\n".join(parts) if parts else "No scenarios in this run."

    # -- scenarios ----------------------------------------------------------------------------

    def _assumptions(self, audit: AuditResult) -> str:
        parts = []
        for name in audit.scenarios:
            info = audit.scenario_info.get(name, {})
            section = [f"### {escape_text(name)}"]
            # From the loader's identity, never the name: a file named "paper" is no preset.
            if info.get("preset"):
                section.append(f"The shipped preset {code_span(str(info['preset']))}.")
            elif info.get("file"):
                section.append(f"Scenario file {code_span(str(info['file']))} (not a shipped "
                               "preset).")
            if info.get("description"):
                section.append(escape_text(info["description"]))
            census = robustness.census_line(info)
            if census:
                section.append(escape_text(census) + f" (`apfcheck scenario show "
                               f"{info.get('preset') or info.get('file') or name} --census` "
                               "lists every key with the quote or reading that fixes it.)")
            assumptions = [robustness.assumption_view(a) for a in info.get("assumptions") or ()]
            if assumptions:
                section.append("\n".join(_assumption_line(a) for a in assumptions))
            else:
                section.append("No assumptions recorded.")
            if info.get("toml"):
                section.append(
                    "<details><summary>scenario TOML</summary>\n\n"
                    + _code_block(info["toml"], "toml")
                    + "\n\n</details>"
                )
            parts.append("\n\n".join(section))
        return "\n\n".join(parts)


def _incomplete_note(audit: AuditResult) -> str:
    if audit.complete:
        return ""
    reason = audit.incomplete_reason or "the run stopped early"
    return (f"**Incomplete run:** {escape_text(reason)}. Only the claims that finished are "
            "reported below.")


def _badge(result: ClaimResult) -> str:
    view = robustness.robustness_view(result)
    note = f" ({view['not_assessed_note']})" if view["not_assessed_note"] else ""
    return f"*{view['label']}*{note}"


def _robustness(result: ClaimResult) -> str:
    view = robustness.robustness_view(result)
    line = f"**Robustness:** *{view['label']}*: {escape_text(view['reason'])}"
    if view["not_assessed_note"]:
        line += f" ({escape_text(view['not_assessed_note'])}: see the notes below)"
    if view["undeclared"]:
        line += ("\n\nThe check read scenario keys that neither the text nor an assumption "
                 "covers (see `apfcheck scenario show --census`): "
                 + ", ".join(code_span(k) for k in view["undeclared"]) + ".")
    if view["changed"]:
        line += "\n\nReadings that change the verdict: " + ", ".join(
            code_span(c) for c in view["changed"]) + "."
    if not view["rows"]:
        return line
    rows = [(escape_cell(r["assumption"]), escape_cell(r["reading"]),
             ("**" + escape_cell(r["status"]) + "** (changed)") if r["changed"]
             else escape_cell(r["status"]), escape_cell(r["corrected"] or "—"),
             escape_cell(r["note"] or "")) for r in view["rows"]]
    body = _table(("assumption", "reading", "verdict", "corrected", "note"), rows)
    return (f"{line}\n\n<details><summary>re-runs under other readings ({len(rows)})"
            f"</summary>\n\n{body}\n\n</details>")


def _assumption_line(a: Mapping[str, Any]) -> str:
    head = f"{code_span(a['id'])}: " if a["id"] else ""
    line = f"- {head}{escape_text(a['text'])}"
    if a.get("declares"):
        line += "\n  Declares: " + ", ".join(code_span(k) for k in a["declares"]) + "."
    if a["readings"]:
        line += "\n  Readings: " + "; ".join(
            f"{code_span(r['name'])} ({code_span(r['sets'])}"
            + (f"; cites {escape_text(r['cites'])}" if r.get("cites") else "") + ")"
            for r in a["readings"])
    return line


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = [
        "| " + " | ".join(header) + " |",
        "|" + "|".join("---" for _ in header) + "|",
    ]
    lines.extend("| " + " | ".join(row) + " |" for row in rows)
    return "\n".join(lines)


def _fields_table(fields: Mapping[str, Any]) -> str:
    """A field/value table; long values go into code blocks below it."""
    rows = []
    blocks = []
    for key, value in _flatten(fields):
        text = common.compact(value)
        if common.is_long(text):
            rows.append((escape_cell(key), "see below"))
            pretty = value if isinstance(value, str) else json.dumps(
                to_jsonable(value), ensure_ascii=False, indent=2
            )
            blocks.append(f"{escape_text(key)}:\n\n{_code_block(pretty)}")
        else:
            rows.append((escape_cell(key), code_span(text, in_table=True)))
    return "\n\n".join([_table(("field", "value"), rows), *blocks])


_flatten = common.flatten


def _witness(witness: Witness) -> str:
    head = f"**Witness** ({code_span(witness.kind)}):"
    data = dict(witness.data)
    rows = data.get("rows")
    if witness.kind == "comparison" and _is_row_list(rows):
        data.pop("rows")
        columns = list(dict.fromkeys(k for row in rows for k in row))
        body = _table(
            [escape_cell(c) for c in columns],
            [[escape_cell(common.compact(row.get(c, ""))) for c in columns] for row in rows],
        )
        return "\n\n".join([head, body] + ([_fields_table(data)] if data else []))
    return "\n\n".join([head, _fields_table(data)])


_is_row_list = common.is_row_list


def _revalidation(check: RecheckResult) -> str:
    verdict = "confirmed" if check.ok else "**failed**"
    line = f"**Re-validation:** {verdict} by {escape_text(check.method)}"
    if check.shares_code_with_finder is not None:
        line += (" (shares no code with the finder)" if not check.shares_code_with_finder
                 else " (shares code with the finder)")
    return line + (f": {escape_text(check.detail)}" if check.detail else "")


def _evidence(evidence: Mapping[str, Any], figures_dir: str) -> str:
    lines = ["**Evidence:**", ""]
    extra = []
    for key, value in evidence.items():
        if key == "figures" and isinstance(value, list | tuple):
            extra.extend(
                _image(name, figures_dir, name) for name in map(str, value)
            )
            continue
        if key == "traceback" and isinstance(value, list | tuple):
            extra.append(f"{key}:\n\n" + _code_block("\n".join(map(str, value))))
            continue
        text = common.compact(value)
        if isinstance(value, str) and "\n" not in value:
            # Prose (an explanation, a reading of the paper) reads best as text, however long.
            lines.append(f"- {escape_text(key)}: {escape_text(value)}")
        elif common.is_long(text):
            pretty = value if isinstance(value, str) else json.dumps(
                to_jsonable(value), ensure_ascii=False, indent=2
            )
            extra.append(
                f"<details><summary>{escape_text(key)}</summary>\n\n"
                + _code_block(pretty)
                + "\n\n</details>"
            )
        else:
            lines.append(f"- {escape_text(key)}: {code_span(text)}")
    return "\n\n".join(["\n".join(lines).rstrip(), *extra])


_reproduce = common.reproduce_command
