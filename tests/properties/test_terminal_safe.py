"""Whatever text apfcheck prints through terminal_safe (paths, names), the line holds no
character that can drive or reorder the terminal, and it reads back as the exact text: nothing
is printed raw and nothing is dropped (docs/limits.md)."""

import ast
import unicodedata

from hypothesis import example, given
from hypothesis import strategies as st

from apfcheck.textsafe import terminal_safe

#: Where escapes live: C0/C1 controls, the bidi and zero-width format characters, the line and
#: paragraph separators, a surrogate, and the backslash and quotes that escaping must not
#: make ambiguous.
HOSTILE = st.sampled_from([
    "\x1b", "\x1b[31m", "\x07", "\r", "\n", "\t", "\x00", "\x7f", "\x85", "\x9b",
    "\u202a", "\u202b", "\u202c", "\u202d", "\u202e", "\u2066", "\u2067", "\u2068", "\u2069",
    "\u200e", "\u200f", "\u061c", "\u200b", "\ufeff", "\u2028", "\u2029", "\ud800",
    "\\", "\\x1b", "\\u202e", '"', "'", "a", "é", "/", " ",
])
TEXT = st.one_of(st.text(), st.lists(st.one_of(HOSTILE, st.text(max_size=3))).map("".join))


@given(TEXT)
@example("audit\u202etxt.exe")
@example("red\x1b[31maudit")
@example("back\\slash\x1b")
@example("\\x1b\x1b")  # a literal backslash-x-1-b, then a real ESC
def test_terminal_safe_is_printable_and_reads_back_exactly(text):
    shown = terminal_safe(text)
    assert shown.isprintable()
    assert not any(unicodedata.category(c) in ("Cc", "Cf", "Zl", "Zp", "Cs") for c in shown)
    if text.isprintable():
        assert shown == text
    else:
        assert ast.literal_eval('"' + shown.replace('"', '\\"') + '"') == text
