"""Text from files made safe to print on a terminal: one helper for every name the CLI shows.

A mission name (or a path, or an error message quoting either) can hold a
newline, which would forge an extra output line, or an ANSI escape sequence
(``\\x1b[2J`` clears the screen, OSC 8 forges links). :func:`printable` writes
every control or format character (Unicode categories Cc, Cf, Zl, Zp: C0/C1
controls, DEL, bidi overrides, line and paragraph separators) as a Python
escape (``\\n``, ``\\x1b``, ``\\u202e``) and leaves all other text as it is,
so ordinary names, paths and non-ASCII letters print unchanged. Backslashes
are left alone (a literal ``\\n`` in a name then looks like an escaped
newline; it still cannot break the line).
"""

from __future__ import annotations

import unicodedata

__all__ = ["printable"]

_UNSAFE = frozenset({"Cc", "Cf", "Zl", "Zp"})


def printable(text: object) -> str:
    """``str(text)`` with control and format characters escaped: always a single, inert line."""
    s = str(text)
    if s.isprintable():  # fast path: nothing to escape
        return s
    out = []
    for ch in s:
        if unicodedata.category(ch) in _UNSAFE:
            out.append(ch.encode("unicode_escape").decode("ascii"))
        else:
            out.append(ch)
    return "".join(out)
