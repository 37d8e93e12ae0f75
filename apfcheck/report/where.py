"""The report's "where it holds" section drawn: a phase diagram of a sweep and/or a paving.

:mod:`apfcheck.sweep.where` loads sweeps and pavings into :class:`~apfcheck.sweep.where.PhaseData`;
here :func:`svg` draws one (self-contained SVG, no JavaScript), which
:func:`apfcheck.report.markdown.markdown_section` and :func:`apfcheck.report.html.html_section`
wrap with the certified region in words. Colours follow the verdicts; undecided boxes are
hatched; the base scenario's own point (the paper's parameters) is a black cross. Every text
and attribute value written into the SVG is escaped.
"""

from __future__ import annotations

import html

from apfcheck.sweep.where import PhaseData, format_number

__all__ = ["COLOURS", "LEGEND", "svg"]

COLOURS = {"PROVED": "#2e7d32", "NOT_REFUTED": "#00838f", "REFUTED": "#c62828",
           "INCONCLUSIVE": "#f9a825", "ERROR": "#6a1b9a", "NOT_APPLICABLE": "#9e9e9e",
           "INVALID": "#424242", "proved": "#2e7d32", "refuted": "#c62828",
           "undecided": "#f9a825", "NONNEGATIVE": "#1565c0", "NEGATIVE": "#ef6c00"}


def _attr(value: object) -> str:
    """``value`` safe inside a double- or single-quoted SVG/HTML attribute value."""
    return html.escape(str(value), quote=True)


def svg(d: PhaseData, *, size: int = 360, uid: str = "1") -> str:
    """The phase diagram as standalone SVG text (``uid`` keeps ids unique in one page)."""
    pad = 48
    w = h = size
    (x0, x1), (y0, y1) = d.xrange, d.yrange
    sx = (w - 2 * pad) / ((x1 - x0) or 1.0)
    sy = (h - 2 * pad) / ((y1 - y0) or 1.0)

    def X(v: float) -> float:
        return pad + (v - x0) * sx

    def Y(v: float) -> float:
        return h - pad - (v - y0) * sy

    uid = _attr(uid)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" id="where-svg-{uid}" width="{w}" '
           f'height="{h}" '
           f'viewBox="0 0 {w} {h}" role="img" aria-label="{_attr(d.title)}">',
           f'<defs><pattern id="hatch-{uid}" width="6" height="6" patternUnits="userSpaceOnUse" '
           'patternTransform="rotate(45)"><rect width="6" height="6" fill="#fff3c4"/>'
           '<line x1="0" y1="0" x2="0" y2="6" stroke="#f9a825" stroke-width="2"/></pattern>'
           '</defs>',
           f'<rect x="{pad}" y="{pad}" width="{w - 2 * pad}" height="{h - 2 * pad}" '
           'fill="none" stroke="#555"/>']
    for bx0, bx1, by0, by1, status in d.boxes:
        fill = f"url(#hatch-{uid})" if status == "undecided" else COLOURS.get(status, "#999")
        out.append(f'<rect class="box {_attr(status)}" x="{X(bx0):.2f}" y="{Y(by1):.2f}" '
                   f'width="{(bx1 - bx0) * sx:.2f}" height="{(by1 - by0) * sy:.2f}" '
                   f'fill="{_attr(fill)}" fill-opacity="0.55" stroke="#fff" '
                   'stroke-width="0.3"/>')
    for px, py, status in d.points:
        out.append(f'<circle class="point {_attr(status)}" cx="{X(px):.2f}" cy="{Y(py):.2f}" '
                   f'r="6" fill="{_attr(COLOURS.get(status, "#999"))}" stroke="#000" '
                   'stroke-width="0.5">'
                   f'<title>{html.escape(status)} at {html.escape(d.x)}={format_number(px)}'
                   + (f", {html.escape(d.y)}={format_number(py)}" if d.y else "")
                   + '</title></circle>')
    if d.base is not None:
        bx, by = X(d.base[0]), Y(d.base[1])
        out.append(f'<g class="base-point"><line x1="{bx - 8}" y1="{by - 8}" x2="{bx + 8}" '
                   f'y2="{by + 8}" stroke="#000" stroke-width="2.5"/><line x1="{bx - 8}" '
                   f'y1="{by + 8}" x2="{bx + 8}" y2="{by - 8}" stroke="#000" '
                   'stroke-width="2.5"/><title>the base scenario\'s point</title></g>')
    for v in (x0, x1):
        out.append(f'<text x="{X(v):.1f}" y="{h - pad + 16}" font-size="11" '
                   f'text-anchor="middle">{format_number(v)}</text>')
    out.append(f'<text x="{w / 2}" y="{h - 8}" font-size="12" text-anchor="middle">'
               f'{html.escape(d.x)}</text>')
    if d.y:
        for v in (y0, y1):
            out.append(f'<text x="{pad - 6}" y="{Y(v) + 4:.1f}" font-size="11" '
                       f'text-anchor="end">{format_number(v)}</text>')
        out.append(f'<text x="14" y="{h / 2}" font-size="12" text-anchor="middle" '
                   f'transform="rotate(-90 14 {h / 2})">{html.escape(d.y)}</text>')
    out.append("</svg>")
    return "\n".join(out)


#: The colours and marks of :func:`svg`, said in words under the section's heading.
LEGEND = ("green: proved (for every parameter of a box) or PROVED at a point; teal: "
           "NOT_REFUTED at a point (searched, nothing found); red: refuted; "
           "hatched yellow: undecided at the depth limit; for a numeric column, blue: value "
           ">= 0 and orange: value < 0 at a point; black cross: the base scenario's own point")
