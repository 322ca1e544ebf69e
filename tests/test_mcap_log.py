"""run.mcap: the run's channels read back with the mcap library; crash-safe chunks; export-log --format mcap."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.reader import NonSeekingReader, make_reader

from airo_mission.cli import main
from airo_mission.engine.session import execute
from airo_mission.mission.loader import load_mission
from airo_mission.telemetry.channels import SCHEMAS, TOPICS
from airo_mission.telemetry.rows import COLUMNS, ROW_FIELDS, TelemetryRow, format_row

ROOT = Path(__file__).resolve().parent.parent


def _messages(path: Path) -> list[tuple[str, int, dict]]:
    with open(path, "rb") as f:
        return [(ch.topic, m.log_time, json.loads(m.data)) for _, ch, m in make_reader(f).iter_messages()]


def _csv_rows(run_dir: Path) -> list[list[str]]:
    return [line.split(",") for line in (run_dir / "telemetry.csv").read_text().splitlines()[1:]]


def _events(run_dir: Path) -> list[dict]:
    return [json.loads(x) for x in (run_dir / "events.jsonl").read_text().splitlines()]


def test_a_completed_dry_run_has_its_channels_one_telemetry_message_per_tick_and_events_in_order(
    tmp_path: Path,
) -> None:
    result = execute(load_mission(ROOT / "missions" / "course-A.yaml"), backend_name="sim", out_dir=tmp_path / "r")
    assert result.result == "completed"
    run_dir = tmp_path / "r"
    with open(run_dir / "run.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    topics = {c.topic: c for c in summary.channels.values()}
    assert set(topics) == set(TOPICS)
    for topic, channel in topics.items():
        schema = summary.schemas[channel.schema_id]
        assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
        assert (schema.name, json.loads(schema.data)) == SCHEMAS[topic]
    messages = _messages(run_dir / "run.mcap")
    rows = [m for topic, _, m in messages if topic == "/telemetry"]
    csv_rows = _csv_rows(run_dir)
    assert len(rows) == len(csv_rows) == result.summary["ticks"] > 400
    assert [f"{r['t_s']:.3f}" for r in rows] == [r[0] for r in csv_rows]
    assert [r["state"] for r in rows] == [r[COLUMNS.index("state")] for r in csv_rows]
    assert rows[0]["detector_statistic"] is None  # NaN (no detector armed) is null, as JSON has no NaN
    events = [(t, m) for topic, t, m in messages if topic == "/events"]
    assert [m for _, m in events] == _events(run_dir)
    times = [t for t, _ in events]
    assert times == sorted(times)
    assert events[-1][1]["event"] == "run_ended"
    states = [m for topic, _, m in messages if topic == "/state"]
    assert any(s["phase"] == "traverse" and s["kind"] == "tbranch" for s in states)
    assert states[-1]["result"] == "completed"


@pytest.mark.slow
def test_a_run_killed_with_sigkill_leaves_an_mcap_file_readable_up_to_its_last_chunk(tmp_path: Path) -> None:
    run_dir = tmp_path / "killed"
    proc = subprocess.Popen(
        [sys.executable, "-m", "airo_mission.cli", "dry-run", str(ROOT / "missions" / "course-A.yaml"),
         "--realtime", "--quiet", "--out", str(run_dir)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path,
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:  # ~3 s of rows on disk, however loaded the machine is
            csv = run_dir / "telemetry.csv"
            if csv.exists() and csv.read_text().count("\n") > 61:
                break
            assert proc.poll() is None, "the run ended before it could be killed"
            time.sleep(0.1)
        else:
            pytest.fail("no telemetry after 120 s")
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    csv_rows = [r for r in _csv_rows(run_dir) if len(r) == len(COLUMNS)]
    read: list[dict] = []
    with open(run_dir / "run.mcap", "rb") as f:
        try:
            for _, channel, message in NonSeekingReader(f).iter_messages(log_time_order=False):
                if channel.topic == "/telemetry":
                    read.append(json.loads(message.data))
        except Exception:  # noqa: BLE001 - the torn tail of a killed writer ends the file
            pass
    assert len(read) >= 40
    assert len(read) >= len(csv_rows) - 20  # at most one chunk (1 s of ticks) lost
    assert [f"{r['t_s']:.3f}" for r in read] == [r[0] for r in csv_rows[: len(read)]]


def test_export_log_writes_run_mcap_for_a_run_recorded_without_one(tmp_path: Path) -> None:
    run_dir = tmp_path / "r"
    execute(load_mission(ROOT / "missions" / "course-A.yaml"), backend_name="sim", out_dir=run_dir)
    live = _messages(run_dir / "run.mcap")
    (run_dir / "run.mcap").unlink()  # as a run recorded before the MCAP writer
    assert main(["export-log", str(run_dir), "--format", "mcap"]) == 0
    exported = _messages(run_dir / "run.mcap")
    for topic in ("/events", "/state"):
        assert [m for t, _, m in exported if t == topic] == [m for t, _, m in live if t == topic], topic

    def as_csv(messages: list) -> list[str]:  # the live file has full precision, the CSV its fixed formats
        return [format_row(TelemetryRow(**{k: float("nan") if v is None else v for k, v in m.items()}), "r")
                for t, _, m in messages if t == "/telemetry"]

    assert as_csv(exported) == as_csv(live) and len(as_csv(live)) > 400
    assert not list(run_dir.glob("*.tmp"))


def test_export_log_mcap_of_a_non_run_directory_or_a_bad_row_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["export-log", str(tmp_path), "--format", "mcap"]) == 2
    assert "not a run directory" in capsys.readouterr().err
    run_dir = tmp_path / "r"
    execute(load_mission(ROOT / "missions" / "course-A.yaml"), backend_name="sim", out_dir=run_dir)
    lines = (run_dir / "telemetry.csv").read_text().splitlines(keepends=True)
    lines[5] = "0.3,step0,TORQUE,oops\n"
    (run_dir / "telemetry.csv").write_text("".join(lines))
    before = (run_dir / "run.mcap").read_bytes()
    assert main(["export-log", str(run_dir), "--format", "mcap"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "telemetry.csv:6: not a telemetry row" in err[0]
    assert (run_dir / "run.mcap").read_bytes() == before  # nothing lost


def test_a_resumed_run_sets_the_first_part_aside_and_export_joins_them(tmp_path: Path) -> None:
    from airo_mission.engine.signals import StopRequest

    class StopAfter(StopRequest):
        """A Ctrl-C at the 250th tick (course A's T-branch is done by then: a checkpoint to resume from)."""

        def __init__(self) -> None:
            super().__init__()
            self.polls = 0

        @property
        def requested(self) -> bool:
            self.polls += 1
            if self.polls >= 250 and self.signum is None:
                self.signum = 2
            return self.signum is not None

    run_dir = tmp_path / "r"
    mission = load_mission(ROOT / "missions" / "course-A.yaml")
    assert execute(mission, backend_name="sim", out_dir=run_dir, stop=StopAfter()).result == "interrupted"
    first = _messages(run_dir / "run.mcap")  # finished: the seeking reader reads it
    last = [m for t, _, m in first if t == "/events"][-1]
    assert last["event"] == "run_ended" and last["result"] == "interrupted"
    assert execute(mission, backend_name="sim", resume=run_dir).result == "completed"
    assert _messages(run_dir / "run.part1.mcap") == first  # the first part, set aside as it was
    second = _messages(run_dir / "run.mcap")
    telemetry = [m for part in (first, second) for t, _, m in part if t == "/telemetry"]
    assert len(telemetry) == len(_csv_rows(run_dir))
    assert main(["export-log", str(run_dir), "--format", "mcap", "-o", str(tmp_path / "whole.mcap")]) == 0
    whole = _messages(tmp_path / "whole.mcap")
    assert [m for t, _, m in whole if t == "/events"] == _events(run_dir)
    # every channel names the run and the segment its file holds, as telemetry.csv's rows and the events do
    run_id = _events(run_dir)[0]["run_id"]
    assert {topic: _channel_metadata(run_dir / "run.part1.mcap")[topic] for topic in ("/telemetry", "/events")} \
        == {t: {"mission": "course-A", "run_id": run_id, "segment": "0"} for t in ("/telemetry", "/events")}
    assert _channel_metadata(run_dir / "run.mcap")["/telemetry"] == {"mission": "course-A", "run_id": run_id,
                                                                    "segment": "1"}
    assert _channel_metadata(tmp_path / "whole.mcap")["/telemetry"] == {"mission": "course-A", "run_id": run_id,
                                                                       "segments": "0,1"}
    header = (run_dir / "telemetry.csv").read_text().splitlines()[0].split(",")
    assert {(r[header.index("run_id")], r[header.index("segment")]) for r in _csv_rows(run_dir)} \
        == {(run_id, "0"), (run_id, "1")}


def _channel_metadata(path: Path) -> dict[str, dict[str, str]]:
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return {ch.topic: dict(ch.metadata) for ch in summary.channels.values()}


def test_a_row_message_carries_the_numbers_telemetry_csv_holds() -> None:
    """row_json (a format string, once per tick) is valid JSON of the row as telemetry.csv writes it: the
    same value in every column (NaN/inf as null), so run.mcap and telemetry.csv never disagree."""
    import json
    import math

    from hypothesis import given, settings
    from hypothesis import strategies as st

    from airo_mission.telemetry.channels import row_json
    from airo_mission.telemetry.rows import TelemetryRow, format_row

    floats = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([math.nan, math.inf, -math.inf, 0.0])
    names = st.sampled_from(["step1_approach", "step0", "step12_maintenance", "aborting", "idle", 'a "quoted" \\ one'])
    modes = st.sampled_from(["TORQUE", "ANGLE", "BRAKE", "IDLE"])

    def cell(text: str) -> object:
        try:
            value = float(text)
        except ValueError:
            return text
        return value if math.isfinite(value) else None

    @settings(max_examples=300, deadline=None)
    @given(st.tuples(floats, names, modes, *[floats] * (len(ROW_FIELDS) - 3)))
    def check(values: tuple) -> None:  # type: ignore[type-arg]
        row = TelemetryRow(*values)
        message = json.loads(row_json(row))
        assert list(message) == list(ROW_FIELDS)  # the row's values (run_id and segment are the events')
        csv_cells = format_row(row, "r").rstrip("\n").split(",")[: len(ROW_FIELDS)]
        expected = [values[i] if isinstance(values[i], str) else cell(c) for i, c in enumerate(csv_cells)]
        assert list(message.values()) == expected

    check()


def _row(t_s: float) -> TelemetryRow:
    values: list = [t_s, "straight", "torque"] + [0.5] * (len(ROW_FIELDS) - 3)
    return TelemetryRow(*values)


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
@pytest.mark.parametrize("threaded", [True, False])
def test_a_write_error_on_the_writer_thread_is_raised_on_the_tick_thread(tmp_path: Path, threaded: bool) -> None:
    from airo_mission.telemetry.mcap_log import FLUSH_EVERY_ROWS, McapLog

    (tmp_path / "run.mcap").symlink_to("/dev/full")  # every write to the OS fails: ENOSPC
    log = McapLog(tmp_path, threaded=threaded)
    deadline = time.monotonic() + 60
    with pytest.raises(OSError) as exc:
        for i in range(FLUSH_EVERY_ROWS):  # the 20th row closes a chunk: the first write to the OS
            log.row(_row(i * 0.05))
        while time.monotonic() < deadline:  # the writer thread runs when it gets the GIL
            log.row(_row(99.0))
            time.sleep(0.01)
    assert exc.value.errno == 28
    log.close()  # does not hang on the stopped writer, and has nothing more to raise


@pytest.mark.parametrize("threaded", [True, False])
def test_rows_and_events_keep_their_order_through_the_writer_thread(tmp_path: Path, threaded: bool) -> None:
    from airo_mission.telemetry.mcap_log import McapLog

    log = McapLog(tmp_path, flush_every=3, threaded=threaded)
    for i in range(50):
        log.row(_row(i * 0.05))
        if i % 7 == 0:
            log.event({"t_s": i * 0.05, "event": "note", "text": str(i)})
    log.event({"t_s": 2.5, "event": "run_ended", "result": "completed"})
    got = [(topic, m) for topic, _t, m in _messages(tmp_path / "run.mcap") if topic != "/state"]
    expected: list = []
    for i in range(50):
        expected.append(("/telemetry", round(i * 0.05, 3)))  # telemetry.csv's t_s: milliseconds
        if i % 7 == 0:
            expected.append(("/events", str(i)))
    expected.append(("/events", None))
    assert [(topic, m["t_s"] if topic == "/telemetry" else m.get("text")) for topic, m in got] == expected


@pytest.mark.parametrize("realtime", [True, False])
def test_a_real_time_run_writes_mcap_from_a_thread_and_a_dry_run_in_blocks(tmp_path: Path, realtime: bool) -> None:
    from airo_mission.engine.clock import SimClock, WallClock
    from airo_mission.engine.session import Session

    loaded = load_mission(ROOT / "missions" / "course-A.yaml")
    session = Session(loaded, backend_name="sim", out_dir=tmp_path / "r", clock=WallClock() if realtime else SimClock())
    session.build()
    try:
        assert session.mcap_log is not None
        assert (session.mcap_log._thread is not None) is realtime  # the tick only queues when it has a deadline
    finally:
        session.mcap_log.close()
        session.release()


@pytest.mark.parametrize(
    ("t_s", "expected"),
    [(1.25, 1_250_000_000), (0.0, 0), (3, 3_000_000_000), (-0.05, 7), (math.nan, 7), (math.inf, 7), (-math.inf, 7),
     (True, 7), (None, 7), ("1.0", 7)],
)
def test_log_time_of_a_frame_time(t_s: object, expected: int) -> None:
    """Frame times become non-negative nanoseconds; anything else (negative, NaN, inf, not a number) the default."""
    from airo_mission.telemetry.channels import time_ns

    assert time_ns(t_s, 7) == expected


def _readable_rows(path: Path) -> int:
    """``/telemetry`` messages a reader gets from the file as it is on disk now (a crashed writer's view)."""
    n = 0
    with open(path, "rb") as f:
        try:
            for _, channel, _m in NonSeekingReader(f).iter_messages(log_time_order=False):
                n += channel.topic == "/telemetry"
        except Exception:  # noqa: BLE001 - the open chunk's torn tail
            pass
    return n


def test_a_dry_run_writes_run_mcap_in_blocks_that_reach_the_disk_whole(tmp_path: Path) -> None:
    """Between blocks nothing new is on disk; at each block's last row its whole chunk is (SIGKILL loses ≤ 1 s)."""
    from airo_mission.telemetry.mcap_log import FLUSH_EVERY_ROWS, McapLog

    log = McapLog(tmp_path, threaded=False)
    seen = []
    for i in range(3 * FLUSH_EVERY_ROWS):
        log.row(_row(i * 0.05))
        if i % 5 == 0:
            log.event({"t_s": i * 0.05, "event": "note", "text": str(i)})
        seen.append(_readable_rows(tmp_path / "run.mcap"))
    assert seen[FLUSH_EVERY_ROWS - 2] == 0
    assert seen[FLUSH_EVERY_ROWS - 1] == FLUSH_EVERY_ROWS
    assert seen[2 * FLUSH_EVERY_ROWS - 2] == FLUSH_EVERY_ROWS
    assert seen[-1] == 3 * FLUSH_EVERY_ROWS
    log.row(_row(99.0))
    log.close()  # the last, partial block and the summary section
    assert len([m for t, _, m in _messages(tmp_path / "run.mcap") if t == "/telemetry"]) == 3 * FLUSH_EVERY_ROWS + 1


def test_blocks_and_the_writer_thread_write_the_same_file(tmp_path: Path) -> None:
    from airo_mission.telemetry.mcap_log import McapLog

    files = []
    for threaded in (True, False):
        run_dir = tmp_path / str(threaded)
        run_dir.mkdir()
        log = McapLog(run_dir, flush_every=7, threaded=threaded)
        for i in range(45):
            log.row(_row(i * 0.05))
            if i % 6 == 0:
                log.event({"t_s": i * 0.05, "event": "transition", "to": f"step{i}"})
        log.event({"t_s": 2.5, "event": "run_ended", "result": "completed"})
        files.append((run_dir / "run.mcap").read_bytes())
    assert files[0] == files[1]
