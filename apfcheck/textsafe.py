"""Making user-supplied text safe to print on a terminal.

Scenario files, paths and claim ids are user input; printed raw, an ESC sequence could
recolour or clear the terminal, a BEL ring it, a CR or newline forge extra lines, and a bidi
control such as U+202E (right-to-left override) reorder what the line seems to say.
:func:`terminal_safe` is the one place that defuses them (report files have their own escaping
in :mod:`apfcheck.report`).
"""

from __future__ import annotations

__all__ = ["terminal_safe"]


def terminal_safe(text: object) -> str:
    """``text`` on one line, with every non-printable character shown as a Python escape.

    Non-printable means what :meth:`str.isprintable` says: control characters (ESC, BEL, CR,
    newline, tab), format characters (the bidi controls U+202A-U+202E, U+2066-U+2069,
    U+200E, U+200F, U+061C, zero-width spaces), separators other than the space, surrogates
    and unassigned code points.  Nothing is dropped: once anything is escaped, backslashes
    are doubled too, so the line reads back exactly as a Python string literal would.  Text
    that is all printable is returned unchanged.

    Examples
    --------
    >>> terminal_safe("fire\\x1b[2J\\x07 one\\r\\ntwo")
    'fire\\\\x1b[2J\\\\x07 one\\\\r\\\\ntwo'
    >>> print(terminal_safe("audit\\u202etxt.exe"))
    audit\\u202etxt.exe
    >>> terminal_safe("forêt 1")
    'forêt 1'
    """
    s = str(text)
    if s.isprintable():
        return s
    return "".join("\\\\" if c == "\\" else c if c.isprintable() else repr(c)[1:-1] for c in s)
