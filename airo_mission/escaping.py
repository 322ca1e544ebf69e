"""One escaping rule per output format, for every piece of text that came from a file or a person.

A mission's name and description, a pipe file's feature names, an inspection
stop's label, code and note, an operator's name and live notes: all of it is
*text*, never markup, a formula, a link or a terminal command. Each output
format has exactly one function here, and every writer of that format calls
it on such text (issue 29, item 4: hardening per property, not per channel):

- **terminal** (:func:`terminal`): control and format characters (C0/C1, DEL,
  bidi overrides, line and paragraph separators) written as Python escapes,
  so a name can neither forge an output line nor send an ANSI/OSC sequence.
- **HTML** (:func:`html`): ``& < > " '`` as entities (what Jinja2's
  autoescape does; the report's HTML templates have autoescape on).
- **Markdown** (:func:`markdown`): one inline line with no raw HTML (``<``,
  ``>`` and ``&`` as entities, so no tag, comment or entity survives) and no
  Markdown construct (``\\ ` * _ [ ] | ~`` backslash-escaped everywhere, a
  a leading ``#``, ``-``, ``+``, ``=`` or ``1.`` marker escaped), so text cannot open a link, an
  image, a heading or a table cell. The only links a Markdown writer emits
  are its own, through :func:`markdown_link`, which links http(s) URLs only
  and leaves any other scheme (``javascript:``, ``data:``, ``file:``) as
  inert text.
- **CSV** (:func:`csv_cell`): a text cell that a spreadsheet would read as a
  formula (it starts with ``= + - @``, a tab or a carriage return) gets a
  leading apostrophe (OWASP's "CSV injection" rule); a cell that is a plain
  number (``-0.013``) is a number and stays as it is.

The test of all of them together is ``tests/test_escaping.py``: hostile text
from a mission, a pipe file and an operator note goes through the real
writers (a dry-run, ``report`` in HTML and Markdown, ``observations.csv``,
the terminal) and comes out inert in each.
"""

from __future__ import annotations

import math
import re
import unicodedata
from urllib.parse import urlsplit

__all__ = ["terminal", "printable", "html", "markdown", "markdown_link", "csv_cell", "is_web_url", "ESCAPERS"]

_UNSAFE = frozenset({"Cc", "Cf", "Zl", "Zp"})


def terminal(text: object) -> str:
    """``str(text)`` with control and format characters escaped: always a single, inert line.

    Backslashes are left alone (a literal ``\\n`` in a name then looks like an
    escaped newline; it still cannot break the line), and all other text,
    non-ASCII letters included, prints unchanged.
    """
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


printable = terminal  # the name the CLI has used since the first hardening round


_HTML = {"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&#34;", "'": "&#39;"}


def html(text: object) -> str:
    """``str(text)`` as HTML text (element content or a quoted attribute value)."""
    return "".join(_HTML.get(ch, ch) for ch in str(text))


# Inline Markdown: entities for the HTML characters, a backslash for the
# characters that open a construct anywhere in a line (CommonMark allows a
# backslash before any ASCII punctuation, so the rendered text is unchanged).
_MD_ENTITY = {"&": "&amp;", "<": "&lt;", ">": "&gt;"}
_MD_BACKSLASH = frozenset("\\`*_[]|~")
# a heading, list item, block quote or setext underline: only where the line starts, followed by a space
_MD_LEADING = re.compile(r"^(\s*)(#{1,6}|[+\-*=]+|\d{1,9}[.)])(?=\s|$)")


def markdown(text: object) -> str:
    """``str(text)`` as one line of inline Markdown text: no HTML, no link, no construct, no line break."""
    s = terminal(str(text).replace("\r\n", " ").replace("\n", " ").replace("\r", " "))
    out = []
    for ch in s:
        if ch in _MD_ENTITY:
            out.append(_MD_ENTITY[ch])
        elif ch in _MD_BACKSLASH:
            out.append("\\" + ch)
        else:
            out.append(ch)
    escaped = "".join(out)
    # a list item, heading, setext underline or ordered list at the start of the line
    return _MD_LEADING.sub(lambda m: m.group(1) + "\\" + m.group(2), escaped, count=1)


def is_web_url(url: object) -> bool:
    """True for an absolute http:// or https:// URL with a host (the only links a report writes)."""
    try:
        parts = urlsplit(str(url).strip())
    except ValueError:
        return False
    return parts.scheme.lower() in ("http", "https") and bool(parts.netloc) and terminal(url) == str(url)


def markdown_link(text: object, url: object) -> str:
    """A Markdown link to ``url`` when it is http(s), else the text and the URL as inert text."""
    label = markdown(text)
    if not is_web_url(url):
        return f"{label} ({markdown(url)})" if str(url) else label
    target = str(url).strip().replace("(", "%28").replace(")", "%29").replace(" ", "%20")
    target = target.replace("<", "%3C").replace(">", "%3E")
    return f"[{label}]({target})"


_FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def csv_cell(value: object) -> object:
    """A CSV cell value: text that would start a formula gets a leading ``'``; numbers stay numbers."""
    if not isinstance(value, str) or not value.startswith(_FORMULA_START):
        return value
    try:
        if math.isfinite(float(value)) and value.strip() == value:
            return value  # "-0.013": a number, which a spreadsheet reads as one
    except ValueError:
        pass
    return "'" + value


ESCAPERS = {"terminal": terminal, "html": html, "markdown": markdown, "csv": csv_cell}
