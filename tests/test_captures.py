"""Inspection stops that record: the snapshot and command captures, failures that do not stop the mission."""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import pytest

from airo_mission.cli import main
from airo_mission.engine.clock import WallClock
from airo_mission.engine.session import execute
from airo_mission.mission.loader import load_mission_text

MISSION = """\
version: 1
name: captures
steps:
  - straight: {distance_m: 0.1}
  - inspect: {label: "weld 7", dwell_s: 1, code: BAF, note: "surface corrosion", capture: %s}
  - straight: {distance_m: 0.05}
"""


def _run(tmp_path: Path, capture: str, **kw: object):  # type: ignore[no-untyped-def]
    loaded = load_mission_text(MISSION % capture, str(tmp_path / "m.yaml"))
    return execute(loaded, out_dir=tmp_path / "run", **kw)  # type: ignore[arg-type]


def _capture_event(result) -> dict:  # type: ignore[no-untyped-def]
    (event,) = [e for e in result.events if e["event"] == "capture"]
    return event


def test_a_snapshot_stores_the_sensor_state_and_a_plot_and_is_listed_in_the_observations(tmp_path: Path) -> None:
    result = _run(tmp_path, "{snapshot: {seconds: 3}}")
    assert result.summary["result"] == "completed"
    event = _capture_event(result)
    assert event["ok"] and sorted(event["files"]) == ["captures/step1-weld-7.json", "captures/step1-weld-7.png"]
    state = json.loads((tmp_path / "run" / "captures" / "step1-weld-7.json").read_text())
    rows = (tmp_path / "run" / "telemetry.csv").read_text().splitlines()
    t_stop = event["t_s"]
    # the sensor state is the newest row the engine had at the stop, not something the simulator knows
    last_before = [r.split(",") for r in rows[1:] if float(r.split(",")[0]) <= t_stop][-1]
    assert state["sensors"]["t_s"] == pytest.approx(float(last_before[0]))
    assert state["code"] == "BAF" and state["note"] == "surface corrosion"
    assert (tmp_path / "run" / "captures" / "step1-weld-7.png").read_bytes()[:4] == b"\x89PNG"
    started = next(e for e in result.events if e["event"] == "inspection_started")
    assert started["code"] == "BAF" and started["note"] == "surface corrosion"
    with open(tmp_path / "run" / "observations.csv", newline="") as f:
        kinds = [(r["kind"], r["detail"]) for r in csv.DictReader(f)]
    assert ("capture", "captures/step1-weld-7.json, captures/step1-weld-7.png") in kinds


def test_a_command_capture_stores_its_output_with_the_label_and_distance_as_arguments(tmp_path: Path) -> None:
    argv = json.dumps([sys.executable, "-c", "import sys; print('|'.join(sys.argv[1:]))"])
    result = _run(tmp_path, f"{{command: {{argv: {argv}, timeout_s: 30}}}}")
    event = _capture_event(result)
    assert event["ok"] and event["files"] == ["captures/step1-weld-7.txt"]
    label, distance = (tmp_path / "run" / "captures" / "step1-weld-7.txt").read_text().strip().split("|")
    assert label == "weld 7" and float(distance) == pytest.approx(event["distance_m"], abs=1e-3)


@pytest.mark.parametrize(
    ("code", "message"),
    [("import sys; sys.exit(4)", "exited 4"), ("import time; time.sleep(30)", "ran past timeout_s 0.5 s")],
)
def test_a_command_capture_that_fails_or_hangs_is_recorded_and_the_mission_goes_on(
    tmp_path: Path, code: str, message: str
) -> None:
    argv = json.dumps([sys.executable, "-c", code])
    result = _run(tmp_path, f"{{command: {{argv: {argv}, timeout_s: 0.5}}}}")
    event = _capture_event(result)
    assert not event["ok"] and message in event["message"]
    assert result.summary["result"] == "completed" and result.exit_code == 0


def test_on_the_wall_clock_the_stop_waits_for_a_capture_only_up_to_its_timeout(tmp_path: Path) -> None:
    argv = json.dumps([sys.executable, "-c", "import time; time.sleep(30)"])
    result = _run(tmp_path, f"{{command: {{argv: {argv}, timeout_s: 1.0}}}}", clock=WallClock())
    event = _capture_event(result)
    assert not event["ok"] and ("overran" in event["message"] or "ran past timeout_s" in event["message"])
    inspect = result.summary["steps"][1]
    # the dwell (1 s) and the capture's 1 s ran side by side; the loop kept ticking meanwhile
    assert 0.9 <= inspect["duration_s"] <= 3.0 and result.summary["result"] == "completed"


def test_an_unknown_capture_is_a_configuration_error_before_anything_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mission = tmp_path / "m.yaml"
    mission.write_text(MISSION % "{camera9000: {}}")
    assert main(["dry-run", str(mission), "--out", str(tmp_path / "run")]) == 2
    assert "unknown capture 'camera9000'" in capsys.readouterr().err and not (tmp_path / "run").exists()
