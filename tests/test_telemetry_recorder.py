"""Recorder formats, flush policy, run directories, summary shape."""

from __future__ import annotations

import json
import math
from datetime import UTC, datetime
from pathlib import Path

import pytest

from airo_mission.errors import ConfigError
from airo_mission.telemetry.recorder import COLUMNS, Recorder, json_safe
from airo_mission.telemetry.run_dir import default_run_dir
from airo_mission.telemetry.run_lock import claim_run_dir
from airo_mission.telemetry.summary import build_summary, step_entry


def _row(i: int) -> tuple[object, ...]:
    return (0.05 * i, "step0", "TORQUE", -34.46, -46.03, -21.5, -18.4, -1.0, -1.0, math.nan, -1.0, 0.0, 0.0025 * i, 0.05,
            math.nan)


def test_rows_have_fixed_formats(tmp_path: Path) -> None:
    rec = Recorder(tmp_path, run_id="c0ffee", segment=2)
    rec.row(_row(3))
    rec.close()
    lines = (tmp_path / "telemetry.csv").read_text().splitlines()
    assert lines[0] == ",".join(COLUMNS)
    assert lines[1] == ("0.150,step0,TORQUE,-34.4600,-46.0300,-21.5000,-18.4000,-1.0000,-1.0000,nan,-1.0000,0.0000,"
                        "0.00750,0.0500,nan,c0ffee,2")


def test_a_recorder_without_a_run_id_names_a_fresh_one_and_refuses_one_that_would_break_the_line(
        tmp_path: Path) -> None:
    rec = Recorder(None)
    rec.row(_row(1))
    rec.row(_row(2))
    ids = {line.rstrip("\n").split(",")[COLUMNS.index("run_id")] for line in rec.lines[1:]}
    assert ids == {rec.run_id} and len(rec.run_id) == 32
    for bad in ("a,b", "50%", "x\ny", "", "é"):
        with pytest.raises(ConfigError, match="is not a run id"):
            Recorder(None, run_id=bad or "\t")
    with pytest.raises(ConfigError, match="not a segment number"):
        Recorder(None, run_id="r1", segment=-1)


def test_flushed_every_20_rows_and_with_the_row_of_a_tick_that_had_events(tmp_path: Path) -> None:
    # A tick's events reach the disk with its row (one flush for a state change's several events);
    # the events that end or checkpoint a run at once (recorder.FLUSH_AT_ONCE).
    rec = Recorder(tmp_path, flush_every=20)
    path = tmp_path / "telemetry.csv"
    for i in range(19):
        rec.row(_row(i))
    assert len(path.read_text().splitlines()) == 1  # header only: still buffered
    rec.row(_row(19))
    assert len(path.read_text().splitlines()) == 21
    rec.row(_row(20))
    rec.event({"t_s": 1.05, "distance_m": 0.05, "event": "detection", "delta_psi2_deg": 1.2})
    rec.event({"t_s": 1.05, "distance_m": 0.05, "event": "transition", "to": "step1_traverse"})
    assert (tmp_path / "events.jsonl").read_text() == ""  # the tick is not over
    rec.row(_row(21))  # its row: the events and the rows so far, flushed
    assert len(path.read_text().splitlines()) == 23
    events = (tmp_path / "events.jsonl").read_text().splitlines()
    assert [json.loads(e)["event"] for e in events] == ["detection", "transition"]
    rec.row(_row(22))
    rec.event({"t_s": 1.15, "distance_m": 0.06, "event": "fault", "kind": "over_torque"})
    assert len(path.read_text().splitlines()) == 24  # a fault: at once, with the rows before it
    assert json.loads((tmp_path / "events.jsonl").read_text().splitlines()[-1])["event"] == "fault"
    rec.close()


def test_in_memory_without_a_run_directory() -> None:
    rec = Recorder(None)
    rec.row(_row(1))
    rec.event({"t_s": 0.05, "event": "x", "value": math.nan})
    rec.write_summary({"result": "completed"})
    rec.close()
    assert len(rec.lines) == 2 and rec.events[0]["value"] is None


def test_run_dir_refuses_a_non_empty_directory(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()  # an existing empty directory (a claim removes one it made itself if it stays empty)
    claim = claim_run_dir(out, "m")
    assert claim.path == out and out.is_dir()
    claim.release()
    claim_run_dir(out, "m").release()  # empty: fine
    (out / "telemetry.csv").write_text("x")
    with pytest.raises(ConfigError, match="not empty"):
        claim_run_dir(out, "m")


def test_default_run_dir_name(tmp_path: Path) -> None:
    now = datetime(2026, 1, 2, 3, 4, 5, tzinfo=UTC)
    first = default_run_dir("course D", tmp_path, now)
    assert first.name == "course-D-20260102T030405Z"
    first.mkdir()
    assert default_run_dir("course D", tmp_path, now).name == "course-D-20260102T030405Z-2"


def test_summary_document_shape() -> None:
    steps = [step_entry(0, "tbranch", "completed", "ok", 2, 1.0, 7.5, [{"t_s": 3.0, "distance_m": 0.2, "delta_psi2_deg": 1.3}])]
    doc = build_summary(
        mission="m", result="completed", reason="all", exit_code=0, steps=steps, sim_time_s=7.5, wall_time_s=0.1, seed=4
    )
    for key in ("mission", "result", "reason", "steps", "sim_time_s", "wall_time_s", "seed"):
        assert key in doc
    assert doc["steps"][0]["duration_s"] == pytest.approx(6.5)
    assert set(doc["steps"][0]) >= {"index", "kind", "result", "reason", "attempts", "duration_s", "detections"}
    with pytest.raises(ValueError):
        build_summary(mission="m", result="bogus", reason="", exit_code=0, steps=[], sim_time_s=0, wall_time_s=0, seed=None)


def test_json_safe() -> None:
    assert json_safe({"a": math.inf, "b": [1.0000000001, math.nan]}) == {"a": None, "b": [1.0, None]}
