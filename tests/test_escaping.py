"""One escaping rule per output format (issue 29, item 4), checked as a property through the real writers.

Hostile text (HTML, Markdown, ``javascript:`` links, spreadsheet formulas,
control characters) is written into a mission (name, description, ``job:``,
an inspection stop's label, code and note), a pipe file (its name) and an
operator note (``--operator`` and a scripted live ``note``); a real dry-run
makes the run directory, ``report`` writes HTML and Markdown from it, the
run's ``observations.csv`` is read back, and the terminal output of both
commands is captured. In each format the text must be inert: no tag or
link but the report's own, no formula cell, no control character.
Which bug fails it: a template value without the Markdown rule (raw
``<script>`` or ``[x](javascript:…)`` in report.md), an observations cell
written without the CSV rule, a name printed without the terminal rule.
"""

from __future__ import annotations

import csv
import io
import json
import unicodedata
from html.parser import HTMLParser
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from markdown_it import MarkdownIt

from airo_mission.cli import main
from airo_mission.escaping import csv_cell, html, is_web_url, markdown, markdown_link, terminal

HOSTILE = [
    "<script>alert(1)</script>", "<img src=x onerror=alert(1)>", "<!-- c -->", "&lt;b&gt;", "&#106;avascript:",
    "[click](javascript:alert(1))", "![i](javascript:alert(1))", "<javascript:alert(1)>", "[r]: javascript:x",
    "=HYPERLINK(\"http://evil\",\"x\")", "+1+1", "-2+3", "@SUM(A1:A2)", "\tcmd", "=1", "| a | b |", "# head",
    "- item", "1. item", "**b** _i_ `c`", "\x1b[2J", "\x1b]8;;http://evil\x07x\x1b]8;;\x07", "\u202etxt", "a\nb\rc",
    "\\", "javascript:alert(1)", "data:text/html,<b>x</b>", "~~s~~",
]

# the report's own markup: what the templates write, and nothing else may appear
HTML_TAGS = {"html", "head", "meta", "title", "style", "body", "h1", "h2", "h3", "p", "table", "tr", "th", "td",
             "span", "figure", "img", "figcaption", "br", "div", "ul", "li", "strong", "em", "small", "section"}
MD_TAGS = {"h1", "h2", "h3", "p", "table", "thead", "tbody", "tr", "th", "td", "em", "img", "strong", "br"}


class _Tags(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.text: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, dict(attrs)))

    def handle_data(self, data: str) -> None:
        self.text.append(data)


def _parse(markup: str) -> _Tags:
    p = _Tags()
    p.feed(markup)
    p.close()
    return p


def _assert_inert_markup(markup: str, allowed: set[str]) -> None:
    """Only the report's own tags; every link or image source is an embedded PNG or http(s); no handler."""
    for tag, attrs in _parse(markup).tags:
        assert tag in allowed, f"unexpected <{tag}> in the output"
        for name, value in attrs.items():
            assert not name.startswith("on"), f"event handler {name} on <{tag}>"
            if name in ("href", "src"):
                assert (value or "").startswith("data:image/png;base64,") or is_web_url(value), (tag, name, value)


def _render_md(text: str) -> str:
    return MarkdownIt("commonmark", {"html": True}).enable("table").enable("strikethrough").render(text)


def _assert_terminal_clean(out: str) -> None:
    bad = [c for c in out if c != "\n" and unicodedata.category(c) in ("Cc", "Cf", "Zl", "Zp")]
    assert not bad, f"control characters on the terminal: {bad!r}"


def _assert_csv_inert(text: str) -> None:
    for row in csv.reader(io.StringIO(text)):
        for cell in row:
            assert csv_cell(cell) == cell, f"formula cell {cell!r} in observations.csv"


def _yaml(value: object) -> str:
    """Flow-style YAML with every string double-quoted and every non-ASCII character as a \\U escape."""
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_yaml(k)}: {_yaml(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(_yaml(v) for v in value) + "]"
    if isinstance(value, str):
        body = "".join(("\\" + c) if c in '"\\' else c if " " <= c <= "~" else f"\\U{ord(c):08x}" for c in value)
        return f'"{body}"'
    return json.dumps(value)


def _mission(tmp: Path, words: list[str]) -> Path:
    """A small real mission (and pipe file) with hostile text in every free-text field."""
    w = iter(words * 3)
    (tmp / "pipes").mkdir(exist_ok=True)
    pipe = {"version": 1, "name": next(w)[:200] or "p", "inner_diameter_m": 0.104,
            "segments": [{"straight": {"length_m": 1.0, "inclination_deg": 0}}]}
    (tmp / "pipes" / "p.yaml").write_text(_yaml(pipe), encoding="utf-8")
    mission = {
        "version": 1, "name": next(w)[:200] or "m", "description": next(w), "pipe": "pipes/p.yaml",
        "job": {"site": next(w)[:200], "client": next(w)[:200], "pipe_id": next(w)[:200], "notes": next(w)},
        "backend": {"sim": {"seed": 3}},
        "steps": [{"straight": {"distance_m": 0.2}},
                  {"inspect": {"label": next(w)[:200] or "l", "dwell_s": 1, "code": next(w)[:50] or "c",
                               "note": next(w)[:2000]}},
                  {"straight": {"distance_m": 0.1}}],
    }
    path = tmp / "m.yaml"
    path.write_text(_yaml(mission), encoding="utf-8")
    script = [{"at_s": 1.0, "command": "note", "args": {"text": next(w)[:500] or "n"}}]
    (tmp / "ops.yaml").write_text(_yaml(script), encoding="utf-8")
    return path


def _run_all_writers(tmp: Path, words: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    mission = _mission(tmp, words)
    run = tmp / "run"
    operator = next((x for x in words if x.strip() and x.isprintable()), "op")[:200]
    code = main(["dry-run", str(mission), "--out", str(run), "--quiet", f"--operator={operator}",
                 "--operator-script", str(tmp / "ops.yaml")])
    assert code == 0, capsys.readouterr()
    assert main(["report", str(run)]) == 0
    assert main(["report", str(run), "--format", "md"]) == 0
    captured = capsys.readouterr()
    _assert_terminal_clean(captured.out + captured.err)
    report_html = (run / "report.html").read_bytes().decode("utf-8")  # no newline translation of a \r
    _assert_inert_markup(report_html, HTML_TAGS)
    report_md = (run / "report.md").read_bytes().decode("utf-8")
    _assert_inert_markup(_render_md(report_md), MD_TAGS)
    _assert_csv_inert((run / "observations.csv").read_text(encoding="utf-8"))
    # the text is still there, as text: the inspection stop's label is readable in both reports
    from airo_mission.mission.loader import load_mission

    label = load_mission(mission).mission.steps[1].inspect.label
    assert html(label) in report_html
    assert markdown(label) in report_md


def test_every_hostile_fragment_is_inert_in_every_format(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _run_all_writers(tmp_path, HOSTILE, capsys)


_fragment = st.one_of(st.sampled_from(HOSTILE), st.text(alphabet=st.characters(codec="utf-8",
                                                                             exclude_categories=("Cs",)), max_size=12))
_words = st.lists(st.lists(_fragment, min_size=1, max_size=4).map("".join), min_size=11, max_size=11)


@settings(max_examples=6, deadline=None, phases=(Phase.explicit, Phase.reuse, Phase.generate),
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(words=_words)
def test_hostile_text_through_the_real_writers(tmp_path_factory: pytest.TempPathFactory,
                                               capsys: pytest.CaptureFixture[str], words: list[str]) -> None:
    words = [w.replace("\x00", "") for w in words]  # YAML cannot hold NUL, and the loader says so
    _run_all_writers(tmp_path_factory.mktemp("hostile"), words, capsys)


@given(st.lists(_fragment, max_size=6).map("".join))
def test_the_rules_on_their_own(text: str) -> None:
    md = markdown(text)
    assert "\n" not in md and "\r" not in md
    _assert_inert_markup(_render_md(f"| a |\n|---|\n| {md} |\n"), MD_TAGS)
    _assert_inert_markup(_render_md(f"# {md}\n\n{md}\n"), MD_TAGS)
    _assert_inert_markup(f"<p>{html(text)}</p><td title=\"{html(text)}\">x</td>", {"p", "td"})
    assert "".join(_parse(f"<p>{html(text)}</p>").text) == text
    _assert_terminal_clean(terminal(text))
    cell = csv_cell(text)
    assert cell == text or (cell == "'" + text and text[:1] in "=+-@\t\r")
    _assert_inert_markup(_render_md(markdown_link(text, text)), MD_TAGS | {"a"})


def test_only_web_links_are_links() -> None:
    assert markdown_link("site", "https://example.org/a b") == "[site](https://example.org/a%20b)"
    for url in ("javascript:alert(1)", "JAVASCRIPT:alert(1)", "data:text/html,x", "file:///etc/passwd", "//evil",
                "java\nscript:x", " javascript:x"):
        assert "](" not in markdown_link("x", url)
    assert csv_cell("-0.013") == "-0.013" and csv_cell("-1+2") == "'-1+2" and csv_cell(-1) == -1
