"""Reports: render an :class:`~apfcheck.claims.AuditResult` as self-contained HTML, Markdown
with figure files, and JSON, and write them atomically.

Renderers register under a format name (``html``, ``md``, ``json``); figures are drawn once
per run by :mod:`apfcheck.report.figures` and shared by the renderers that show them.

>>> from apfcheck.report import RENDERERS
>>> list(RENDERERS)
['md', 'html', 'json']
"""

from apfcheck.report.base import (
    PLANNED_FORMATS,
    RENDERERS,
    Renderer,
    get_renderer,
    parse_formats,
    register_renderer,
)
from apfcheck.report.html import HtmlRenderer
from apfcheck.report.jsonreport import JsonRenderer
from apfcheck.report.markdown import MarkdownRenderer
from apfcheck.report.write import FIGURES_DIR, write_reports

for _renderer in (MarkdownRenderer(), HtmlRenderer(), JsonRenderer()):
    if _renderer.name not in RENDERERS:
        register_renderer(_renderer)
del _renderer

__all__ = [
    "FIGURES_DIR",
    "PLANNED_FORMATS",
    "RENDERERS",
    "HtmlRenderer",
    "JsonRenderer",
    "MarkdownRenderer",
    "Renderer",
    "get_renderer",
    "parse_formats",
    "register_renderer",
    "write_reports",
]
