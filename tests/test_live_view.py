"""The terminal live view and status lines: what they show comes from rows and events, keys queue commands.

The end-to-end test runs ``run --backend can --emulate`` in a real terminal
(tmux), watches the view update while the robot drives, presses the hold key
and checks in the run's telemetry that the wheels stopped.
"""

from __future__ import annotations

import io
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rich.console import Console

from airo_mission.engine.session import Session
from airo_mission.mission.loader import load_mission
from airo_mission.operator.live_view import KEYS, LiveView
from airo_mission.operator.snapshot import Snapshot, status_line
from airo_mission.operator.status_lines import StatusLines
from airo_mission.telemetry.rows import COLUMNS

ROOT = Path(__file__).resolve().parent.parent
COURSE_A = ROOT / "missions" / "course-A.yaml"


def _session_at_approach() -> tuple[Session, Snapshot]:
    session = Session(load_mission(COURSE_A), record=False)
    snapshot = Snapshot("course-A", ["straight", "tbranch", "straight"])
    session.subscribe(snapshot)
    runner = session.build()
    runner.start()
    while runner.state.phase != "approach":
        assert runner.tick()
    for _ in range(20):
        runner.tick()
    return session, snapshot


def test_the_snapshot_follows_rows_and_events_and_says_what_the_detector_sees() -> None:
    session, snap = _session_at_approach()
    runner = session.runner
    assert runner is not None
    assert snap.last_row is runner.last_row  # the newest row, not a copy (nothing allocated per tick)
    assert snap.step == 1 and snap.attempt == 1 and snap.detector == "moving_average"
    assert snap.threshold == ("threshold_deg", 1.0)
    stat = runner.last_row.detector_statistic
    assert f"{stat:6.2f}°" in snap.signal() and "/ 1.00°" in snap.signal()
    line = status_line(snap, runner.state, runner.clock.overruns)
    assert "step 1 tbranch approach attempt 1" in line and f"{runner.last_row.odometry_m:6.3f} m" in line
    runner.close()


def test_a_key_queues_its_command_and_the_view_shows_the_decision() -> None:
    session, snap = _session_at_approach()
    runner = session.runner
    assert runner is not None
    out = io.StringIO()
    view = LiveView(session, snap, keys=False, console=Console(file=out, width=140, force_terminal=False))
    view.press("h")
    assert view.message == "hold: sent" and not runner.state.held  # decided by the runner, at its tick
    runner.tick()
    assert runner.state.held and snap.last_command == "hold (keyboard) accepted"
    view.press("?")
    assert "h hold" in view.message  # an unknown key lists the keys
    console = Console(file=io.StringIO(), width=140, record=True)
    console.print(view._render())
    text = console.export_text()
    assert "operator hold (keyboard)" in text and "step 1 tbranch / approach" in text
    # the hold key's line shows why it is not allowed now; resume's shows that it is
    assert "hold — already held" in text and "resume —" not in text
    runner.close()


def test_status_lines_print_once_per_second_on_stderr() -> None:
    session, snap = _session_at_approach()
    out = io.StringIO()
    lines = StatusLines(session, snap, out=out, every_s=0.05)
    lines.idle(0.0)
    lines.idle(0.0)  # within the interval: nothing more
    time.sleep(0.06)
    lines.idle(0.0)
    printed = out.getvalue().splitlines()
    assert len(printed) == 2 and all(p.startswith("course-A: t ") for p in printed)
    assert session.runner is not None
    session.runner.close()


def test_keys_cover_every_command_but_note() -> None:
    assert {name for name, _, _ in KEYS.values()} == {
        "hold", "resume", "switch", "retry", "skip", "abort", "brake", "jog"
    }


def _pane(name: str) -> str:
    return subprocess.run(["tmux", "capture-pane", "-t", name, "-p"], capture_output=True, text=True).stdout


def _wait_for(name: str, predicate, timeout_s: float) -> str:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    text = ""
    while time.monotonic() < deadline:
        text = _pane(name)
        if predicate(text):
            return text
        time.sleep(0.2)
    raise AssertionError(f"timed out; the screen was:\n{text}")


def _distance(text: str) -> float:
    line = next(x for x in text.splitlines() if "driven (odometry)" in x)
    return float(line.split("s")[1].split("m")[0].strip().split()[-1])


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed (.ci/run installs it)")
def test_the_live_view_in_a_terminal_updates_and_its_hold_key_stops_the_wheels(tmp_path: Path) -> None:
    out = tmp_path / "run"
    name = f"airo-live-{time.monotonic_ns()}"
    cmd = f"{sys.executable} -m airo_mission.cli run {COURSE_A} --backend can --emulate --out {out}; sleep 60"
    subprocess.run(["tmux", "new-session", "-d", "-s", name, "-x", "150", "-y", "45", cmd], check=True, cwd=ROOT)
    try:
        first = _wait_for(name, lambda t: "driven (odometry)" in t and "step 0 straight" in t, 60)
        d0 = _distance(first)
        second = _wait_for(name, lambda t: "driven (odometry)" in t and _distance(t) > d0 + 0.02, 30)
        assert "airo-mission live" in second
        subprocess.run(["tmux", "send-keys", "-t", name, "h"], check=True)
        _wait_for(name, lambda t: "operator hold (keyboard)" in t, 10)
        time.sleep(1.5)  # held for a while
        subprocess.run(["tmux", "send-keys", "-t", name, "b"], check=True)  # brake: the run ends now
        _wait_for(name, lambda t: "aborted" in t, 20)
    finally:
        subprocess.run(["tmux", "kill-session", "-t", name], capture_output=True)
    events = [json.loads(x) for x in (out / "events.jsonl").read_text().splitlines()]
    hold = next(e for e in events if e["event"] == "hold_started")
    assert next(e for e in events if e["event"] == "operator_command")["source"] == "keyboard"
    rows = [r.split(",") for r in (out / "telemetry.csv").read_text().splitlines()[1:]]
    i_t, i_v, i_odo = COLUMNS.index("t_s"), COLUMNS.index("speed_mps"), COLUMNS.index("odometry_m")
    held = [r for r in rows if float(r[i_t]) > hold["t_s"] + 0.15]  # two ticks after the key was taken
    assert len(held) >= 20
    assert all(abs(float(r[i_v])) < 1e-3 for r in held)  # the wheels stopped
    assert max(float(r[i_odo]) for r in held) - min(float(r[i_odo]) for r in held) < 0.002


INSPECT_MISSION = """\
version: 1
name: live-map
pipe: courses/A
backend:
  sim: {seed: 1}
control: {torque_nm: -1.0, speed_mps: 0.05}
steps:
  - straight: {distance_m: 0.10}
  - inspect: {label: "weld W1", code: "JN", note: "look for a crack", dwell_s: 6}
  - straight: {distance_m: 0.15}
"""


def test_the_map_rows_say_chainage_next_feature_step_end_and_the_inspect_stop(tmp_path: Path) -> None:
    from airo_mission.operator.control import control_for
    from airo_mission.operator.run_map import EventLog, RunMap, session_mark

    path = tmp_path / "m.yaml"
    path.write_text(INSPECT_MISSION, encoding="utf-8")
    session = Session(load_mission(path), record=False)
    snap = Snapshot("live-map", ["straight", "inspect", "straight"])
    run_map, log = RunMap(session.loaded, session_mark(session)), EventLog()
    for observer in (snap, run_map, log):
        session.subscribe(observer)
    runner = session.build()
    runner.start()
    for _ in range(20):
        runner.tick()
    view = LiveView(session, snap, keys=False, run_map=run_map, event_log=log, control=control_for(session))
    console = Console(file=io.StringIO(), width=160, record=True)
    console.print(view._render())
    text = console.export_text()
    assert "airo-mission live — SIM" in text
    chainage = runner.last_row.odometry_m - run_map.entry_odometry_m  # the engine's odometry from the entry
    assert f"chainage         {chainage:.3f} m from the entry" in text
    # the tee of course A begins 0.50 m from the entry
    assert f"next: segment 1 tee (entry branch → exit main) in {0.5 - chainage:.2f} m" in text
    assert f"step ends in {0.10 - chainage:.2f} m" in text
    while runner.state.step != 1:
        assert runner.tick()
    for _ in range(40):  # 2 s into the 6 s dwell
        runner.tick()
    console = Console(file=io.StringIO(), width=160, record=True)
    console.print(view._render())
    text = console.export_text()
    assert "weld W1 [JN] — look for a crack   dwell 4.0 s left of 6 s" in text
    assert "inspection_started  label=weld W1 code=JN dwell_s=6" in text  # events with their detail
    runner.close()


def _dwell_left(text: str) -> float | None:
    import re

    found = re.search(r"weld W1 \[JN\].*dwell (\d+\.\d) s left", text)
    return float(found.group(1)) if found else None


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed (.ci/run installs it)")
def test_the_terminal_shows_backend_chainage_next_feature_and_the_inspect_countdown(tmp_path: Path) -> None:
    mission = tmp_path / "m.yaml"
    mission.write_text(INSPECT_MISSION.replace("sim: {seed: 1}", "can: {interface: virtual}"), encoding="utf-8")
    out = tmp_path / "run"
    name = f"airo-map-{time.monotonic_ns()}"
    cmd = f"{sys.executable} -m airo_mission.cli run {mission} --backend can --emulate --out {out}; sleep 60"
    subprocess.run(["tmux", "new-session", "-d", "-s", name, "-x", "170", "-y", "50", cmd], check=True, cwd=ROOT)
    try:
        first = _wait_for(name, lambda t: "next: segment 1 tee" in t and "step 0 straight" in t, 60)
        assert "airo-mission live — EMULATED" in first
        chainage_line = next(x for x in first.splitlines() if "chainage" in x)
        assert "m from the entry" in chainage_line
        stop = _wait_for(name, lambda t: _dwell_left(t) is not None, 30)
        left = _dwell_left(stop)
        assert left is not None and "weld W1 [JN]" in stop
        later = _wait_for(name, lambda t: (_dwell_left(t) or left) < left - 1.0, 10)
        assert "of 6 s" in later and "look for a crack" in later
        _wait_for(name, lambda t: "completed" in t, 40)
    finally:
        subprocess.run(["tmux", "kill-session", "-t", name], capture_output=True)
