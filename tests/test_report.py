"""``airo-mission report``: the inspection report of real dry-runs, as HTML, Markdown and PDF."""

from __future__ import annotations

import json
import re
import shutil
from datetime import UTC, datetime
from html.parser import HTMLParser
from pathlib import Path

import pytest
from report_helpers import (
    COURSE_D,
    COURSE_D_FAILING_SEED,
    INSPECTION_ROUTE,
    MISSIONS,
    OPERATOR,
    dry_run,
    events,
)

from airo_mission.cli import main
from airo_mission.escaping import markdown
from airo_mission.report.builder import build_report
from airo_mission.telemetry.causes import AT_JUNCTION

JOB = {"site": "Rue de la Gare 12, Lyon", "pipe_id": "GAS-0042", "client": "Smith & <Sons>"}


class _Tables(HTMLParser):
    """Every table row of an HTML page as a list of cell texts."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[list[str]] = []
        self._cell: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "tr":
            self.rows.append([])
        elif tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag: str) -> None:
        if tag in ("td", "th") and self._cell is not None:
            self.rows[-1].append("".join(self._cell).strip())
            self._cell = None

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell.append(data)


def rows_of(html: str) -> list[list[str]]:
    parser = _Tables()
    parser.feed(html)
    return parser.rows


def _fixed_now() -> datetime:
    return datetime(2026, 1, 2, 3, 4, 5, tzinfo=UTC)


@pytest.fixture(scope="module")
def route_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """inspection-route with a job: block, dry-run with --operator."""
    base = tmp_path_factory.mktemp("route")
    (base / "pipes").mkdir()
    shutil.copy(MISSIONS / "pipes" / "inspection-route.yaml", base / "pipes")
    text = INSPECTION_ROUTE.read_text().replace(
        "on_abort: return\n", "on_abort: return\njob: " + json.dumps(JOB) + "\n"
    )
    assert "job:" in text
    mission = base / "inspection-route.yaml"
    mission.write_text(text)
    return dry_run(base / "run", mission, "--operator", OPERATOR)


@pytest.fixture(scope="module")
def failing_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return dry_run(tmp_path_factory.mktemp("d") / "run", COURSE_D, "--seed", str(COURSE_D_FAILING_SEED))


def test_html_lists_every_stop_tee_and_the_job(route_run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = route_run / "inspection.html"
    assert main(["report", str(route_run), "-o", str(out)]) == 0
    html = out.read_text()
    rows = rows_of(html)
    obs = {r[4]: r for r in rows if len(r) == 12 and r[0].isdigit()}  # #, distance, time, kind, observation...
    for e in events(route_run):
        if e["event"] == "inspection_started":
            assert obs[e["label"]][1] == f"{e['distance_m']:.2f}", e["label"]
            assert obs[e["label"]][3] == "inspection"
    tee = obs["tee, exit branch taken"]
    detection = next(e for e in events(route_run) if e["event"] == "detection")
    assert tee[1] == f"{detection['distance_m']:.2f}" and tee[6] == "1"  # at the trigger, 1 attempt
    header = {r[0]: r[1] for r in rows if len(r) == 2}
    assert header["Operator"] == OPERATOR
    assert header["Site"] == JOB["site"] and header["Pipe"] == JOB["pipe_id"] and header["Client"] == JOB["client"]
    summary = json.loads((route_run / "summary.json").read_text())
    assert summary["started_utc"].endswith("Z") and header["Started (UTC)"].startswith(summary["started_utc"][:16])
    assert header["Pipe network"] == "inspection-route (pipe.yaml of the run)"
    # autoescape: text from files is never markup
    assert "Smith &amp; &lt;Sons&gt;" in html and "<Sons>" not in html and "<crew 2>" not in html
    assert html.count("data:image/png;base64,") == 3  # plan view, distance plot, time plot
    assert (route_run / "observations.csv").exists()  # written when missing


def test_start_time_and_engine_fields_when_the_summary_has_them(route_run: Path, tmp_path: Path) -> None:
    run = tmp_path / "run"
    shutil.copytree(route_run, run)
    summary = json.loads((run / "summary.json").read_text())
    summary.update(started_utc="2026-03-04T08:15:00Z", ended_utc="2026-03-04T08:16:09Z",
                   software_version="9.9.9", robot={"firmware": "2.1", "serial": "A52-007"})
    (run / "summary.json").write_text(json.dumps(summary))
    header = {r[0]: r[1] for r in rows_of(build_report(run, "html").decode()) if len(r) == 2}
    assert header["Started (UTC)"] == "2026-03-04T08:15:00Z" and header["Ended (UTC)"] == "2026-03-04T08:16:09Z"
    assert header["Software"] == "9.9.9" and header["Robot"] == "firmware 2.1, serial A52-007"


def test_same_directory_same_bytes_generation_time_aside(route_run: Path) -> None:
    a = build_report(route_run, "html", now=_fixed_now)
    assert a == build_report(route_run, "html", now=_fixed_now)
    later = build_report(route_run, "html", now=lambda: datetime(2027, 6, 1, tzinfo=UTC))
    assert later != a and later.replace(b"2027-06-01T00:00:00Z", b"2026-01-02T03:04:05Z") == a


def test_markdown_has_the_same_table(route_run: Path) -> None:
    md = build_report(route_run, "md").decode()
    for e in events(route_run):
        if e["event"] == "inspection_started":
            assert f"| {e['distance_m']:.2f} |" in md and f"| {e['label']} |" in md
    assert f"| Operator | {markdown(OPERATOR)} |" in md and "| Operator | Ann O'Hara &lt;crew 2&gt; |" in md
    assert "| Client | Smith &amp; &lt;Sons&gt; |" in md  # no raw HTML in Markdown: entities, which render as the text


def test_a_failed_first_attempt_names_its_cause(failing_run: Path) -> None:
    html = build_report(failing_run, "html").decode()
    rows = rows_of(html)
    failed = [r for r in rows if len(r) == 12 and r[3] == "failed attempt"]
    assert [r[6] for r in failed] == ["1", "2"] and all(r[7] == AT_JUNCTION for r in failed)
    faults = [r for r in rows if len(r) == 6 and "failed" in r[3]]  # the faults-and-failures table
    assert [r[3] for r in faults] == [f"attempt 1 failed: {AT_JUNCTION}", f"attempt 2 failed: {AT_JUNCTION}"]
    assert "step 1: 3" in html  # attempts at the tee in the summary


def test_campaign_directory(tmp_path: Path) -> None:
    out = tmp_path / "camp"
    assert main(["campaign", str(COURSE_D), "--trials", "6", "--seed", "3", "--jobs", "1", "--out", str(out)]) == 0
    assert main(["report", str(out)]) == 0
    html = (out / "report.html").read_text()
    rows = rows_of(html)
    rates = [r for r in rows if len(r) == 7 and r[0] == "course-D"]
    doc = json.loads((out / "campaign.json").read_text())["missions"][0]
    lo, hi = doc["first_attempt_ci"]
    assert rates[0][1] == f"{100 * doc['first_attempt_rate']:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]"
    assert rates[0][2] == "no tee passed straight"
    assert f"traverses failed (late trigger or traction loss): {doc['traverse_failures']}" in html
    # Per junction: one row per T-branch step, the causes of its failed attempts adding up to their count.
    (junction,) = [r for r in rows if len(r) == 8 and r[0] == "course-D"]
    (step,) = doc["tbranch_steps"]
    assert junction[1] == "step 1 branch at 0.50 m" and int(junction[4]) == step["failed_attempts"] > 0
    assert sum(int(n) for n in re.findall(r": (\d+)", junction[5])) == step["failed_attempts"]
    assert int(junction[6]) == step["failed_first_attempts"] > 0
    assert "data:image/png;base64," in html  # campaign.png


def test_older_run_without_pipe_file(route_run: Path, tmp_path: Path) -> None:
    run = tmp_path / "run"
    shutil.copytree(route_run, run)
    (run / "pipe.yaml").unlink()
    header = {r[0]: r[1] for r in rows_of(build_report(run, "html").decode()) if len(r) == 2}
    assert "not in the run directory" in header["Pipe network"]
    pipe = MISSIONS / "pipes" / "inspection-route.yaml"
    assert main(["report", str(run), "--pipe", str(pipe), "-o", str(tmp_path / "r.html")]) == 0
    header = {r[0]: r[1] for r in rows_of((tmp_path / "r.html").read_text()) if len(r) == 2}
    assert header["Pipe network"] == "inspection-route (given with --pipe)"


@pytest.mark.parametrize(
    "args, message",
    [
        (["{missing}"], "not a run directory"),
        (["{run}", "-o", "{tmp}"], "is a directory"),
        (["{run}", "-o", "{tmp}/report"], "must end in .html"),
        (["{run}", "--format", "md", "-o", "{tmp}/r.html"], "must end in .md"),
        (["{run}", "-o", "{tmp}/nowhere/r.html"], "does not exist"),
        (["{run}", "--pipe", "{tmp}/nope.yaml"], "--pipe"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    route_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    fill = {"run": str(route_run), "tmp": str(tmp_path), "missing": str(tmp_path / "missing")}
    assert main(["report", *[a.format(**fill) for a in args]]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not list(tmp_path.glob("*.tmp")) and not (tmp_path / "report").exists()


@pytest.mark.parametrize("name, content", [("summary.json", b"{\"steps\": [" * 5000), ("summary.json", b"\xff\xfe"),
                                           ("telemetry.csv", b"t_s,state\n\xff\xff\n")])
def test_damaged_run_directory(route_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                               name: str, content: bytes) -> None:
    run = tmp_path / "run"
    shutil.copytree(route_run, run)
    (run / name).write_bytes(content)
    assert main(["report", str(run), "-o", str(tmp_path / "r.html")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and name in err
    assert not (tmp_path / "r.html").exists()


def test_pdf_without_weasyprint_is_refused(route_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(__import__("sys").modules, "weasyprint", None)  # import fails as if not installed
    assert main(["report", str(route_run), "-o", str(tmp_path / "r.pdf")]) == 2
    assert "airo-mission[report]" in capsys.readouterr().err and not (tmp_path / "r.pdf").exists()
