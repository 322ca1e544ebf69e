"""The one reader of a run directory (telemetry/record.py): the guards every command that reads runs shares.

Each case failed on main 9709898: ``report``/``plot`` of a live run wrote into
it, ``export-log``/``calibrate -o`` replaced the run's own files, NaN/inf
telemetry gave a traceback or numpy warnings, another run's events were
folded into a summary, ``calibrate RUN RUN`` counted one run twice.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from airo_mission.cli import main
from airo_mission.engine.session import execute
from airo_mission.errors import ConfigError
from airo_mission.mission.loader import load_mission
from airo_mission.telemetry.record import (
    EVENTS_FORMAT,
    output_path,
    read_events,
    read_telemetry,
    run_identity,
    telemetry_cap_bytes,
)
from airo_mission.telemetry.run_lock import claim_existing

ROOT = Path(__file__).resolve().parent.parent
MISSIONS = ROOT / "missions"


@pytest.fixture(scope="module")
def course_a(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "a"
    execute(load_mission(MISSIONS / "course-A.yaml"), backend_name="sim", seed=1, out_dir=out)
    return out


@pytest.fixture()
def run(course_a: Path, tmp_path: Path) -> Path:
    """A private copy of a finished course-A run."""
    dest = tmp_path / "run"
    shutil.copytree(course_a, dest)
    return dest


def _files(run_dir: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(run_dir.iterdir())}


def _one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


# ------------------------------------------------------------------ a live run


@pytest.mark.parametrize("argv", [["report"], ["plot"], ["plot", "-o", "{tmp}/p.png"], ["report", "--format", "md"]])
def test_report_and_plot_of_a_live_run_refuse_and_write_nothing(
    run: Path, tmp_path: Path, argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    before = _files(run)
    with claim_existing(run):  # as a run still writing it holds the directory
        code = main([argv[0], str(run), *[a.format(tmp=tmp_path) for a in argv[1:]]])
    assert code == 2
    assert "another process is writing it" in _one_line_error(capsys)
    assert _files(run) == before and not (tmp_path / "p.png").exists()


# ------------------------------------------------------------------ outputs


@pytest.mark.parametrize("name", ["frames.blf", "telemetry.csv", "events.jsonl", "summary.json"])
def test_export_log_never_replaces_a_file_of_the_run(run: Path, name: str, capsys: pytest.CaptureFixture[str]) -> None:
    (run / "frames.blf").write_bytes(b"LOGG-a frame log")
    before = _files(run)
    for fmt in ("candump", "mcap"):
        assert main(["export-log", str(run), "--format", fmt, "-o", str(run / name)]) == 2
        assert "a file of the run being read" in _one_line_error(capsys)
    assert _files(run) == before


def test_export_mcap_default_keeps_the_runs_own_run_mcap(run: Path, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    before = (run / "run.mcap").read_bytes()
    assert main(["export-log", str(run), "--format", "mcap"]) == 2
    assert "--overwrite-run-file" in _one_line_error(capsys)
    assert (run / "run.mcap").read_bytes() == before
    assert main(["export-log", str(run), "--format", "mcap", "--overwrite-run-file"]) == 0  # asked for: done


def test_a_link_to_a_run_file_is_a_run_file(run: Path, tmp_path: Path) -> None:
    link = tmp_path / "innocent.csv"
    link.symlink_to(run / "telemetry.csv")
    with pytest.raises(ConfigError, match="a file of the run"):
        output_path(link, run)
    assert output_path(tmp_path / "other.csv", run) == tmp_path / "other.csv"
    assert output_path(run / "plot.png", run) == run / "plot.png"  # a derived output may go beside the record


@pytest.mark.parametrize("name", ["pipe.yaml", "mission.yaml"])
def test_calibrate_never_writes_over_the_runs_pipe_or_mission(run: Path, name: str,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    before = _files(run)
    assert main(["calibrate", str(run), "-o", str(run / name)]) == 2
    assert "a file of the run being read" in _one_line_error(capsys)
    assert _files(run) == before


# ------------------------------------------------------------------ non-finite values


def _poison(run: Path, column: str, value: str, row: int = 30) -> None:
    lines = (run / "telemetry.csv").read_text().splitlines(keepends=True)
    header = lines[0].strip().split(",")
    parts = lines[row].rstrip("\n").split(",")
    parts[header.index(column)] = value
    lines[row] = ",".join(parts) + "\n"
    (run / "telemetry.csv").write_text("".join(lines))


@pytest.mark.parametrize(("command", "column", "value"), [
    ("compare", "psi2_deg", "nan"), ("calibrate", "tau3_nm", "inf"), ("calibrate", "psi1_deg", "-inf"),
    ("compare", "odometry_m", "nan"),
])
def test_non_finite_telemetry_is_refused_with_file_column_and_line(
    run: Path, tmp_path: Path, command: str, column: str, value: str, capsys: pytest.CaptureFixture[str]
) -> None:
    _poison(run, column, value)
    argv = [command, str(run)] + (["-o", str(tmp_path / "robot.yaml")] if command == "calibrate" else
                                  ["-o", str(tmp_path / "c.png")])
    with _no_warnings():
        assert main(argv) == 2
    err = _one_line_error(capsys)
    assert "telemetry.csv:31" in err and column in err and "not a finite number" in err
    assert not (tmp_path / "robot.yaml").exists() and not (tmp_path / "c.png").exists()


class _no_warnings:  # noqa: N801 - a context manager used like pytest.warns
    def __enter__(self) -> None:
        import warnings

        self._ctx = warnings.catch_warnings()
        self._ctx.__enter__()
        warnings.simplefilter("error")  # a numpy RuntimeWarning would fail the test

    def __exit__(self, *exc: object) -> None:
        self._ctx.__exit__(*exc)


# ------------------------------------------------------------------ one run, once, in order


def _other_run(tmp_path: Path) -> Path:
    out = tmp_path / "other"
    execute(load_mission(MISSIONS / "course-B.yaml"), backend_name="sim", seed=2, out_dir=out)
    return out


def test_summarize_refuses_another_runs_events_folded_in(run: Path, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    other = (_other_run(tmp_path) / "events.jsonl").read_text()
    with open(run / "events.jsonl", "a") as f:
        f.write(other)
    before = _files(run)
    for command in (["summarize"], ["plot"], ["report"]):
        assert main([*command, str(run)]) == 2
        assert "two runs' events in one file" in _one_line_error(capsys)
    assert _files(run) == before


def test_records_with_run_ids_of_two_runs_are_refused(run: Path) -> None:
    lines = [json.loads(x) for x in (run / "events.jsonl").read_text().splitlines()]
    for i, e in enumerate(lines):
        e["run_id"], e["segment"] = ("r-1" if i < 20 else "r-2"), 0
    (run / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in lines))
    with pytest.raises(ConfigError, match=r"events.jsonl:21: a record of run r-2 in run r-1"):
        run_identity(read_events(run))


def test_segments_must_not_go_back_in_number_or_time(run: Path) -> None:
    lines = [json.loads(x) for x in (run / "events.jsonl").read_text().splitlines()]
    for i, e in enumerate(lines):
        e["run_id"], e["segment"] = "r-1", (0 if i < 30 else 1)
    (run / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in lines))
    ident = run_identity(read_events(run))
    assert (ident.run_id, ident.segments, ident.key) == ("r-1", 2, "r-1")
    lines[31]["t_s"] = 0.5  # the second segment starts before the first one ended
    (run / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in lines))
    with pytest.raises(ConfigError, match=r"events.jsonl:32: time runs back to 0.500 s in segment 1"):
        run_identity(read_events(run))
    lines[31]["t_s"], lines[32]["segment"] = lines[30]["t_s"], 0
    (run / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in lines))
    with pytest.raises(ConfigError, match=r"events.jsonl:33: segment 0 after segment 1"):
        run_identity(read_events(run))


def test_calibrate_counts_a_run_once_given_twice_or_copied(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from airo_mission.calibration.estimate import calibrate_runs

    first = tmp_path / "cal"
    execute(load_mission(MISSIONS / "calibration.yaml"), backend_name="sim", seed=3, out_dir=first)
    copy = tmp_path / "copy"
    shutil.copytree(first, copy)
    once = calibrate_runs([first])
    for given in ([first, first], [first, copy]):
        doc = calibrate_runs(given)
        assert doc["runs"] == [str(first)] and len(doc["repeated"]) == 1
        assert doc["written"] == once["written"]  # the intervals are not narrowed by the same data twice
    assert main(["calibrate", str(first), str(copy), "-o", str(tmp_path / "r.yaml")]) == 0
    assert "counted once" in capsys.readouterr().out


# ------------------------------------------------------------------ the policy and the formats


def test_a_torn_last_line_is_dropped_any_other_bad_line_refused(run: Path) -> None:
    text = (run / "events.jsonl").read_text()
    (run / "events.jsonl").write_text(text + '{"event": "transi')
    log = read_events(run)
    assert log.dropped_lines == 1 and len(log.events) == len(text.splitlines())
    lines = text.splitlines(keepends=True)
    lines[4] = "garbage\n"
    (run / "events.jsonl").write_text("".join(lines))
    with pytest.raises(ConfigError, match=r"events.jsonl:5: not an event"):
        read_events(run)
    (run / "events.jsonl").write_text(text)  # the rows are read against the run's events: a readable log
    rows = (run / "telemetry.csv").read_text()
    (run / "telemetry.csv").write_text(rows + "12.3,step2,TOR")
    t = read_telemetry(run)
    assert t.dropped_lines == 1 and len(t) == len(rows.splitlines()) - 1


def test_an_earlier_telemetry_format_is_read_another_is_refused(run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    lines = (run / "telemetry.csv").read_text().splitlines()
    n_old = lines[0].split(",").index("speed_mps") + 1  # before detector_statistic was recorded
    (run / "telemetry.csv").write_text("".join(",".join(x.split(",")[:n_old]) + "\n" for x in lines))
    (run / "summary.json").unlink()
    assert main(["summarize", str(run), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["result"] == "completed"
    (run / "telemetry.csv").write_text("time,angle\n0.05,1.0\n")
    assert main(["summarize", str(run)]) == 2
    assert "header is not the telemetry columns of this version" in _one_line_error(capsys)


def test_a_newer_events_format_is_refused_with_what_to_do(run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    lines = [json.loads(x) for x in (run / "events.jsonl").read_text().splitlines()]
    lines[0]["events_format"] = EVENTS_FORMAT + 1
    (run / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in lines))
    assert main(["summarize", str(run)]) == 2
    err = _one_line_error(capsys)
    assert "written by a newer airo-mission" in err and "events.jsonl:1" in err


def test_the_telemetry_cap_follows_the_available_memory(monkeypatch: pytest.MonkeyPatch, run: Path) -> None:
    import airo_mission.telemetry.record as record

    assert 0 < telemetry_cap_bytes() <= 2 << 30
    size = (run / "telemetry.csv").stat().st_size
    monkeypatch.setattr(record, "_available_bytes", lambda: size * 4)  # room for half the file at 2 B/B
    with pytest.raises(ConfigError, match="this machine can read"):
        read_telemetry(run)


def test_exit_codes_are_defined_once() -> None:
    """airo_mission/exit_codes.py is the one definition: no other module gives an EXIT_ name a number."""
    import re

    pattern = re.compile(r"^\s*EXIT_\w+\s*(?::\s*int\s*)?=\s*-?\d+\b", re.M)
    offenders = [str(p.relative_to(ROOT)) for p in sorted((ROOT / "airo_mission").rglob("*.py"))
                 if p.name != "exit_codes.py" and pattern.search(p.read_text(encoding="utf-8"))]
    assert offenders == []



def test_summarize_streams_the_telemetry_instead_of_a_list_of_rows(run: Path) -> None:
    """summarize's pre-check went through a csv reader holding every row (~17 bytes of RAM per byte of CSV)."""
    import tracemalloc

    path = run / "telemetry.csv"
    header, *rows = path.read_text(encoding="utf-8").splitlines(keepends=True)
    last_t = float(rows[-1].split(",", 1)[0])
    more = [f"{last_t + 0.05 * (i + 1):.3f}," + rows[-1].split(",", 1)[1] for i in range(40_000)]
    path.write_text(header + "".join(rows) + "".join(more), encoding="utf-8")
    size = path.stat().st_size
    tracemalloc.start()
    try:
        assert main(["summarize", str(run), "--json"]) == 0
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 1.5 * size, (peak, size)


def test_the_resumes_last_row_is_streamed_not_the_file_read_whole(run: Path) -> None:
    """engine/checkpoint.last_row read telemetry.csv whole and split it (~2.5x the file at once)."""
    import tracemalloc

    from airo_mission.engine.checkpoint import last_row

    path = run / "telemetry.csv"
    header, *rows = path.read_text(encoding="utf-8").splitlines(keepends=True)
    last_t = float(rows[-1].split(",", 1)[0])
    more = [f"{last_t + 0.05 * (i + 1):.3f}," + rows[-1].split(",", 1)[1] for i in range(40_000)]
    path.write_text(header + "".join(rows) + "".join(more) + "9.9,torn", encoding="utf-8")
    t = read_telemetry(run, columns=("t_s", "odometry_m"))
    tracemalloc.start()
    try:
        got = last_row(run)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert got == (len(t), t.columns["t_s"][-1], t.columns["odometry_m"][-1])  # the torn line is not a row
    assert peak < 0.1 * path.stat().st_size, peak
