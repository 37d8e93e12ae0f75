"""The renderer interface and the registry of report formats.

This module owns how a format name (``md``, ``html``, ``json``) maps to the object that
renders it.  Renderers turn an :class:`~apfcheck.claims.AuditResult` into text and nothing
else: they never run claims and never touch the file system (``write.py`` does).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from apfcheck.errors import InvalidArgument

if TYPE_CHECKING:
    from apfcheck.claims import AuditResult
    from apfcheck.report.figures import FigureSet
    from apfcheck.sweep.where import PhaseData

__all__ = [
    "PLANNED_FORMATS",
    "RENDERERS",
    "REPORT_FILENAME",
    "FigureRenderer",
    "Renderer",
    "get_renderer",
    "parse_formats",
    "register_renderer",
]

#: Formats the CLI documents that may not be registered yet.
PLANNED_FORMATS = ("html",)

#: The file name every format writes: ``report.<ext>``, lower-case letters and digits.  A fixed
#: pattern, because apfcheck deletes a stale report file only if its name has this shape
#: (see :mod:`apfcheck.report.write`): a renderer cannot make it write or delete ``LICENSE``.
REPORT_FILENAME = re.compile(r"report\.[a-z0-9]{1,16}")


@runtime_checkable
class Renderer(Protocol):
    """Turns an audit into the text of one report file.

    Attributes
    ----------
    name
        Format key used by ``--format``, e.g. ``"md"``.
    filename
        File the output is written to inside the report folder, e.g. ``"report.md"``.
    """

    name: str
    filename: str

    def render(self, audit: AuditResult, *, figures_dir: str = "figures") -> str:
        """Return the report text; ``figures_dir`` is where figures are, relative to it."""
        ...


class FigureRenderer:
    """A renderer that shows the figures :func:`~apfcheck.report.write_reports` drew and the
    "where it holds" section; a subclass writes :meth:`page`."""

    #: Tells :func:`~apfcheck.report.write_reports` to pass ``figures=`` and ``where=``.
    uses_figures = True

    def render(self, audit: AuditResult, *, figures_dir: str = "figures",
               figures: FigureSet | None = None, where: Sequence[PhaseData] = ()) -> str:
        """Return the report text of ``audit``.

        Parameters
        ----------
        audit
            The run to report.
        figures_dir
            Folder of figure files, relative to the report.
        figures
            The figures drawn for this audit, or None: the report then says that figures
            were not drawn.
        where
            Diagrams of the "where it holds" section (:mod:`apfcheck.sweep.where`), shown
            after "Paper vs code"; none: no section.
        """
        return self.page(audit, figures_dir, figures, where)

    def page(self, audit: AuditResult, figures_dir: str, figures: FigureSet | None,
             where: Sequence[PhaseData]) -> str:
        """The report text; :meth:`render` documents the arguments."""
        raise NotImplementedError


#: Registered renderers by format name, in registration order.
RENDERERS: dict[str, Renderer] = {}


def register_renderer(renderer: Renderer, *, replace: bool = False) -> Renderer:
    """Register ``renderer`` under ``renderer.name`` and return it.

    Parameters
    ----------
    renderer
        An object with ``name``, ``filename`` and ``render``.
    replace
        Allow replacing a renderer already registered under that name.

    Raises
    ------
    InvalidArgument
        If ``renderer`` does not look like a :class:`Renderer`, its name is taken (and
        ``replace`` is false), its file name is not ``report.<ext>``
        (:data:`REPORT_FILENAME`) or is used by another format.
    """
    if not isinstance(renderer, Renderer):
        raise InvalidArgument(f"renderer needs name, filename and render(), got {renderer!r}")
    name, filename = renderer.name, renderer.filename
    if not isinstance(name, str) or not name.isidentifier() or name != name.lower():
        raise InvalidArgument(f"renderer name must be a lower-case identifier, got {name!r}")
    if not isinstance(filename, str) or not REPORT_FILENAME.fullmatch(filename):
        raise InvalidArgument("renderer filename must be report.<ext> (<ext> lower-case "
                              f"letters and digits), got {filename!r}")
    if name in RENDERERS and not replace:
        raise InvalidArgument(f"a renderer for format {name!r} is already registered")
    for other in RENDERERS.values():
        if other.name != name and other.filename == filename:
            raise InvalidArgument(
                f"renderer filename {filename!r} is already used by format {other.name!r}"
            )
    RENDERERS[name] = renderer
    return renderer


def get_renderer(name: str) -> Renderer:
    """Return the renderer registered for format ``name``.

    Raises
    ------
    InvalidArgument
        ``format: 'html' is not available yet`` for a planned format that is not registered,
        or a message listing the available formats.

    Examples
    --------
    >>> import apfcheck.report
    >>> get_renderer("md").filename
    'report.md'
    """
    try:
        return RENDERERS[name]
    except KeyError:
        pass
    if name in PLANNED_FORMATS:
        raise InvalidArgument(f"format: {name!r} is not available yet")
    raise InvalidArgument(f"format: expected one of {', '.join(RENDERERS)}, got {name!r}")


def parse_formats(text: str | Sequence[str]) -> tuple[str, ...]:
    """Split a ``--format`` value such as ``"md,json"`` and check every name.

    Parameters
    ----------
    text
        Comma-separated names, or a sequence of such strings (repeated options).

    Returns
    -------
    tuple of str
        The names in the order given, without repeats.

    Raises
    ------
    InvalidArgument
        If no format is given or a name is not registered (see :func:`get_renderer`).

    Examples
    --------
    >>> import apfcheck.report
    >>> parse_formats("json, md,json")
    ('json', 'md')
    """
    parts = [text] if isinstance(text, str) else list(text)
    names: list[str] = []
    for part in parts:
        for raw in str(part).split(","):
            name = raw.strip().lower()
            if name and name not in names:
                get_renderer(name)
                names.append(name)
    if not names:
        raise InvalidArgument(f"format: expected at least one format, got {text!r}")
    return tuple(names)
