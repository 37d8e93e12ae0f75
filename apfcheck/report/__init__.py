"""Reports: render an :class:`~apfcheck.claims.AuditResult` as Markdown and JSON, and write
them atomically.

Renderers register under a format name; an HTML renderer plugs in with
:func:`register_renderer` under ``"html"``.

>>> from apfcheck.report import RENDERERS
>>> {"md", "json"} <= set(RENDERERS)
True
"""

from apfcheck.report.base import (
    PLANNED_FORMATS,
    RENDERERS,
    Renderer,
    get_renderer,
    parse_formats,
    register_renderer,
)
from apfcheck.report.jsonreport import JsonRenderer
from apfcheck.report.markdown import MarkdownRenderer
from apfcheck.report.write import FIGURES_DIR, write_reports

for _renderer in (MarkdownRenderer(), JsonRenderer()):
    if _renderer.name not in RENDERERS:
        register_renderer(_renderer)
del _renderer

__all__ = [
    "FIGURES_DIR",
    "PLANNED_FORMATS",
    "RENDERERS",
    "JsonRenderer",
    "MarkdownRenderer",
    "Renderer",
    "get_renderer",
    "parse_formats",
    "register_renderer",
    "write_reports",
]
