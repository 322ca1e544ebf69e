"""Frameless ticks: a read() BackendError holds the last command and row until sensor_timeout_s."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from airo_mission.engine.session import execute
from airo_mission.mission.loader import check_file, load_mission_text

MISSION = """\
version: 1
name: frameless
pipe: courses/A
backend:
  sim:
    seed: 3
    faults: [{{kind: comm_loss, at_s: 1.0, duration_s: {duration_s}}}]
control: {{torque_nm: -1.0, speed_mps: 0.05}}
safety: {{sensor_timeout_s: 0.2}}
steps:
  - straight: {{distance_m: 0.2}}
"""


def _run(tmp_path: Path, duration_s: float) -> tuple[list[str], list[dict[str, object]], str]:
    loaded = load_mission_text(MISSION.format(duration_s=duration_s), str(tmp_path / "m.yaml"))
    result = execute(loaded, out_dir=tmp_path / "run", seed=3)
    rows = (tmp_path / "run" / "telemetry.csv").read_text().splitlines()[1:]
    return rows, result.events, result.result


def test_a_short_loss_repeats_the_last_row_and_is_bracketed_by_events(tmp_path: Path) -> None:
    rows, events, result = _run(tmp_path, 0.1)
    assert result == "completed"
    repeats = [i for i in range(1, len(rows)) if rows[i] == rows[i - 1]]
    assert repeats, "no frameless tick was recorded"
    assert repeats == list(range(repeats[0], repeats[0] + len(repeats)))  # one gap
    lost = [e for e in events if e["event"] == "frames_lost"]
    resumed = [e for e in events if e["event"] == "frames_resumed"]
    assert len(lost) == len(resumed) == 1 and "communication lost" in str(lost[0]["error"])
    assert resumed[0]["ticks_without_frame"] == len(repeats)


def test_a_loss_past_the_timeout_is_a_stale_sensor_fault(tmp_path: Path) -> None:
    rows, events, result = _run(tmp_path, 1.0)
    assert result == "faulted"
    fault = next(e for e in events if e["event"] == "fault")
    assert fault["kind"] == "stale_sensor" and "communication lost" in str(fault["reason"])
    assert not [e for e in events if e["event"] == "frames_resumed"]


def test_a_fifo_as_mission_file_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "m.yaml"
    os.mkfifo(fifo)
    [error] = check_file(fifo)
    assert "not a regular file (a FIFO)" in error.message


@pytest.mark.parametrize("ref", ["/etc/hostname", "../outside.yaml", "link.yaml"])
def test_a_pipe_path_outside_the_missions_folder_is_not_opened(tmp_path: Path, ref: str) -> None:
    (tmp_path / "outside.yaml").write_text("secret_key: SECRET-1\n")
    folder = tmp_path / "missions"
    folder.mkdir()
    (folder / "link.yaml").symlink_to(tmp_path / "outside.yaml")
    mission = folder / "m.yaml"
    mission.write_text(f"version: 1\nname: p\npipe: {ref}\nsteps:\n  - straight: {{distance_m: 0.1}}\n")
    errors = check_file(mission)
    assert [(e.path, e.line) for e in errors] == [("pipe", 3)]
    assert "must be inside the mission's folder" in errors[0].message
    assert "secret_key" not in errors[0].message
