"""telemetry.csv's rows name their run and segment, and every reader checks them (issue 29 item 2, rows).

Each row ends with ``run_id`` and ``segment`` (docs/records.md "Segments"):
the events' run id, and 0 for the first segment, +1 per resume. Every reader
of the file (summarize, the observations, report, plot, calibrate, compare,
export-log, view) reads it through the one run reader, which refuses rows of
two runs, segments that go back, and rows that are not the events' run or
segments, each with one line naming the file and the line. A run directory
of the previous format (no run columns) is still read, its segments taken
from the ``resumed`` events; it is not resumed (another version's columns).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from airo_mission.calibration.runs import read_runs
from airo_mission.cli import main
from airo_mission.engine.session import execute
from airo_mission.errors import ConfigError
from airo_mission.mission.loader import load_mission
from airo_mission.report.builder import run_context
from airo_mission.report.inputs import load_run, write_observations
from airo_mission.telemetry.record import read_events, read_telemetry, run_identity
from airo_mission.telemetry.rows import COLUMNS, ROW_FIELDS
from airo_mission.telemetry.segments import segment_starts
from tests.test_segments import StopAfter, _fact, _metres

ROOT = Path(__file__).resolve().parent.parent
MISSION = ROOT / "missions" / "course-A.yaml"
I_RUN, I_SEG = COLUMNS.index("run_id"), COLUMNS.index("segment")


@pytest.fixture(scope="module")
def two_segments(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """course A stopped by a SIGINT in the tee's approach and resumed: one run in two segments."""
    out = tmp_path_factory.mktemp("two") / "run"
    loaded = load_mission(MISSION)
    assert execute(loaded, backend_name="sim", seed=1, out_dir=out, stop=StopAfter(160)).result == "interrupted"
    assert execute(loaded, backend_name="sim", resume=out).result == "completed"
    return out


@pytest.fixture
def run(two_segments: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(two_segments, tmp_path / "run"))


def _rows(run_dir: Path) -> tuple[str, list[list[str]]]:
    header, *rows = (run_dir / "telemetry.csv").read_text(encoding="utf-8").splitlines()
    return header, [r.split(",") for r in rows]


def _write(run_dir: Path, header: str, rows: list[list[str]]) -> None:
    (run_dir / "telemetry.csv").write_text(header + "\n" + "".join(",".join(r) + "\n" for r in rows), encoding="utf-8")


def _resumed(run_dir: Path) -> dict:
    (e,) = [e for e in read_events(run_dir).events if e["event"] == "resumed"]
    return e


def test_a_resumed_runs_rows_carry_segment_0_then_1_and_the_run_id_of_its_events_and_summary(
        two_segments: Path) -> None:
    header, rows = _rows(two_segments)
    assert header.split(",") == list(COLUMNS) and header.endswith(",run_id,segment")
    ident = run_identity(read_events(two_segments))
    summary = json.loads((two_segments / "summary.json").read_text(encoding="utf-8"))
    assert ident.segments == 2 and ident.run_id and summary["run_id"] == ident.run_id
    assert {r[I_RUN] for r in rows} == {ident.run_id}
    k = _resumed(two_segments)["rows"]
    assert 0 < k < len(rows)
    assert [r[I_SEG] for r in rows] == ["0"] * k + ["1"] * (len(rows) - k)  # segment 1 from the resume's row on
    t = read_telemetry(two_segments)
    assert t.run_id == ident.run_id and "run_id" not in t.columns and list(t.columns["segment"][k - 1:k + 1]) == [0, 1]
    assert segment_starts(read_events(two_segments).events, list(t.columns["t_s"]), t.columns["segment"]) == [k]


# ------------------------------------------------------------------ mixed runs, every reader

READERS = [
    pytest.param(["summarize"], id="summarize"),
    pytest.param(["report", "--format", "md"], id="report"),
    pytest.param(["plot"], id="plot"),
    pytest.param(["calibrate", "-o", "{tmp}/robot.yaml"], id="calibrate"),
    pytest.param(["compare"], id="compare"),
    pytest.param(["export-log", "--format", "mcap", "-o", "{tmp}/out.mcap"], id="export-log"),
]


def _refused(command: list[str], run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> str:
    before = {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()}
    args = [a.replace("{tmp}", str(tmp_path)) for a in command[1:]]
    assert main([command[0], str(run_dir), *args]) == 2, command
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err  # one line, no traceback
    assert {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()} == before  # nothing written
    return err[0]


@pytest.mark.parametrize("command", READERS)
def test_a_telemetry_file_mixing_two_runs_is_refused_by_every_reader_naming_file_and_line(
        run: Path, tmp_path: Path, command: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    header, rows = _rows(run)
    own = rows[0][I_RUN]
    for r in rows[300:]:
        r[I_RUN] = "other-run"  # another run's rows appended after this one's
    _write(run, header, rows)
    err = _refused(command, run, tmp_path, capsys)
    assert f"telemetry.csv:302: a row of run other-run in the rows of run {own}: two runs' telemetry" in err, err


def test_the_observations_refuse_a_file_mixing_two_runs(run: Path) -> None:
    header, rows = _rows(run)
    rows[-1][I_RUN] = "other-run"
    _write(run, header, rows)
    before = (run / "observations.csv").read_bytes()  # the run's own, written when it ended
    with pytest.raises(ConfigError, match=rf"telemetry.csv:{len(rows) + 1}: a row of run other-run in the rows of"):
        write_observations(run)
    assert (run / "observations.csv").read_bytes() == before


@pytest.mark.parametrize("command", READERS[:3])
def test_rows_of_another_run_than_the_events_are_refused(run: Path, tmp_path: Path, command: list[str],
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    header, rows = _rows(run)
    for r in rows:
        r[I_RUN] = "other-run"  # a whole telemetry.csv copied in from another run
    _write(run, header, rows)
    err = _refused(command, run, tmp_path, capsys)
    assert "telemetry.csv:2: rows of run other-run beside the events of run " in err and "events.jsonl" in err, err


def test_segments_that_go_back_or_that_the_events_do_not_have_are_refused(run: Path) -> None:
    header, rows = _rows(run)
    k = _resumed(run)["rows"]
    bad = [list(r) for r in rows]
    bad[k + 5][I_SEG] = "0"  # back to segment 0 in the middle of segment 1
    _write(run, header, bad)
    with pytest.raises(ConfigError, match=rf"telemetry.csv:{k + 7}: segment 0 after segment 1: .*out of order"):
        read_telemetry(run)
    bad = [list(r) for r in rows]
    for r in bad[k + 5:]:
        r[I_SEG] = "2"  # a third segment the events never had
    _write(run, header, bad)
    with pytest.raises(ConfigError, match=rf"telemetry.csv:{k + 7}: rows of segment 2, but .*events.jsonl has "
                                          r"segments 0 to 1"):
        read_telemetry(run)
    bad = [list(r) for r in rows]
    bad[k][I_SEG] = "0"  # the boundary one row later than the resume says
    _write(run, header, bad)
    with pytest.raises(ConfigError, match=rf"telemetry.csv:{k + 3}: segment 1 begins after {k + 1} rows, but its "
                                          rf"resume \(.*events.jsonl:\d+\) came after {k}"):
        read_telemetry(run)
    bad = [list(r) for r in rows]
    bad[3][I_SEG] = "0.5"
    _write(run, header, bad)
    with pytest.raises(ConfigError, match=r"telemetry.csv:5: segment 0.5 after segment 0"):
        read_telemetry(run)


def test_calibrate_knows_a_copy_by_the_rows_run_id_when_the_events_are_gone(two_segments: Path,
                                                                           tmp_path: Path) -> None:
    first, copy = (Path(shutil.copytree(two_segments, tmp_path / n)) for n in ("a", "b"))
    for d in (first, copy):
        (d / "events.jsonl").unlink()
    runs, repeats = read_runs([first, copy])
    assert [r.path for r in runs] == [first] and len(repeats) == 1 and "the same run as" in repeats[0]
    assert runs[0].run_id == _rows(first)[1][0][I_RUN]


# ------------------------------------------------------------------ the previous format


def _previous_format(run_dir: Path) -> None:
    """``run_dir`` as the previous version wrote it: no run columns in telemetry.csv."""
    header, rows = _rows(run_dir)
    _write(run_dir, ",".join(header.split(",")[: len(ROW_FIELDS)]), [r[: len(ROW_FIELDS)] for r in rows])


def test_a_run_directory_of_the_previous_format_is_still_read_by_every_reader(
        run: Path, two_segments: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _previous_format(run)
    t = read_telemetry(run)
    assert t.run_id is None and "segment" not in t.columns
    assert segment_starts(read_events(run).events, list(t.columns["t_s"])) == [_resumed(run)["rows"]]
    assert _metres(_fact(run_context(load_run(run)), "Distance driven")) == pytest.approx(
        _metres(_fact(run_context(load_run(two_segments)), "Distance driven")), abs=1e-9)
    assert [r.kind for r in write_observations(run)] == [r.kind for r in write_observations(two_segments)]
    for command in (["summarize"], ["report", "--format", "md"], ["plot"], ["compare"]):
        assert main([command[0], str(run), *command[1:]]) in (0, 1), command  # compare: 1 when outside its bands
    capsys.readouterr()
    assert json.loads((run / "summary.json").read_text(encoding="utf-8"))["result"] == "completed"


def test_a_run_directory_of_the_previous_format_is_not_resumed(tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert execute(load_mission(MISSION), backend_name="sim", seed=1, out_dir=out,
                   stop=StopAfter(160)).result == "interrupted"
    _previous_format(out)
    before = (out / "telemetry.csv").read_bytes()
    assert main(["run", str(MISSION), "--resume", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "telemetry.csv has the columns of another airo-mission version" in err[0], err
    assert (out / "telemetry.csv").read_bytes() == before


def test_a_resume_after_another_runs_telemetry_is_refused_before_anything_is_appended(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert execute(load_mission(MISSION), backend_name="sim", seed=1, out_dir=out,
                   stop=StopAfter(160)).result == "interrupted"
    header, rows = _rows(out)
    for r in rows:
        r[I_RUN] = "other-run"  # telemetry.csv copied in from another run
    _write(out, header, rows)
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    assert main(["run", str(MISSION), "--resume", str(out)]) == 2  # the command's pre-check: the one reader
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "telemetry.csv:2: rows of run other-run beside the events of run " in err[0], err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    with pytest.raises(ConfigError, match="its telemetry.csv ends with rows of run other-run, not of run "):
        execute(load_mission(MISSION), backend_name="sim", resume=out)  # the engine's own resume too
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
