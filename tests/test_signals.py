"""Signals and crashes: SIGINT/SIGTERM in any state brake, flush and exit 130/143; SIGKILL loses ≤ 1 s.

* In-process, on the real simulator: the runner is ticked by hand into each
  state of course A (straight, T-branch approach, traverse, settle, the last
  straight), then a real SIGTERM/SIGINT is raised at the process while the
  command line's handlers are installed.
* Real subprocesses over CAN (the ``can`` backend against the emulator on a
  ``virtual`` bus, in real time): SIGTERM and SIGINT mid-run; the frame log
  must end in BRAKE frames.
* SIGKILL (no handler runs), on the sim and over CAN: the telemetry on disk is
  an exact prefix of the run's (every tick up to the last flush, at most 20
  rows = 1 s behind), and ``airo-mission summarize`` rebuilds summary.json.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from can_helpers import COURSE_A_QUICK, log_facts
from test_faults_sim import CommandLog

from airo_mission.backends.base import Mode
from airo_mission.backends.sim.backend import SimBackend
from airo_mission.engine.session import Session, execute
from airo_mission.engine.signals import StopRequest, stop_on_signals
from airo_mission.mission.loader import load_mission, load_mission_text
from airo_mission.telemetry.recorder import COLUMNS
from airo_mission.telemetry.rows import without_run_columns

ROOT = Path(__file__).resolve().parent.parent
COURSE_A = ROOT / "missions" / "course-A.yaml"
FLUSH_ROWS = 20  # docs/engine.md: telemetry.csv is flushed every 20 rows (1 s at 50 ms)

LONG_SIM = """\
version: 1
name: long-dwell
backend:
  sim: {seed: 3}
steps:
  - straight: {distance_m: 0.05}
  - inspect: {label: "a long look", dwell_s: 3000}
"""

def _can_command(mission: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "airo_mission.cli", "run", str(mission), "--backend", "can", "--emulate",
            "--out", str(out), "--json"]


def _wait_for(predicate: object, timeout_s: float = 40.0, proc: subprocess.Popen | None = None) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():  # type: ignore[operator]
            return
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the run ended early with exit {proc.returncode}: "
                                 f"{proc.stderr.read().decode()[-2000:] if proc.stderr else ''}")
        time.sleep(0.02)
    raise AssertionError("the run did not get there in time")


def _rows(path: Path) -> list[str]:
    return path.read_text().splitlines() if path.exists() else []


def _check_interrupted(out: Path, doc: dict, code: int) -> None:
    assert doc["result"] == "interrupted" and doc["exit_code"] == code
    assert json.loads((out / "summary.json").read_text()) == doc
    events = [json.loads(x) for x in (out / "events.jsonl").read_text().splitlines()]
    interrupted = [e for e in events if e["event"] == "interrupted"]
    assert len(interrupted) == 1 and interrupted[0]["kind"] == ("sigterm" if code == 143 else "sigint")
    assert events[-1]["event"] == "run_ended" and events[-1]["result"] == "interrupted"
    assert events[-2]["event"] == "transition" and events[-2]["to"] == "interrupted"
    assert len(_rows(out / "telemetry.csv")) - 1 == doc["ticks"]


# ------------------------------------------------------------------ in-process, every state


@pytest.mark.parametrize("state", ["idle", "step0", "step1_approach", "step1_traverse", "step1_settle", "step2"])
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_in_any_state_brakes_flushes_and_exits(
    tmp_path: Path, state: str, sig: signal.Signals, code: int
) -> None:
    loaded = load_mission(COURSE_A)
    backend = CommandLog(SimBackend(loaded.pipe, loaded.robot, loaded.mission.backend.options))
    out = tmp_path / "run"
    out.mkdir()
    stop = StopRequest()
    session = Session(loaded, backend=backend, out_dir=out, stop=stop)
    runner = session.build()
    runner.start()
    while runner.model.state != state:
        assert runner.tick(), f"mission ended before reaching {state}"
    ticks_before = runner.state.tick
    sigint_before = signal.getsignal(signal.SIGINT)
    with stop_on_signals(stop):
        signal.raise_signal(sig)  # delivered to this process; the handler only sets the flag
        assert stop.requested
        result = session.run()
    assert result.exit_code == code
    _check_interrupted(out, result.summary, code)
    assert result.summary["ticks"] == ticks_before  # stopped at the next tick boundary
    interrupted = [s for s in result.summary["steps"] if s["result"] == "interrupted"]
    if state == "idle":  # stopped before the first tick: no step was entered
        assert interrupted == [] and result.summary["ticks"] == 0
    else:
        assert [f"step{s['index']}" for s in interrupted] == [state.split("_")[0]]
    # BRAKE goes out right after the last tick's command, then the backend's own safe stop
    assert [c.mode for _, c in backend.sent[ticks_before:]] == [Mode.BRAKE, Mode.BRAKE]
    assert backend.inner.firmware.mode is Mode.BRAKE  # type: ignore[attr-defined]
    assert signal.getsignal(signal.SIGINT) is sigint_before  # handlers restored (SIG_IGN in a background job)


# ------------------------------------------------------------------ subprocesses over CAN


@pytest.mark.slow
@pytest.mark.parametrize(
    ("sig", "code", "when"),
    [(signal.SIGTERM, 143, "run_started"), (signal.SIGINT, 130, "detector_armed")],
    ids=["sigterm-straight", "sigint-tbranch"],
)
def test_can_run_interrupted_by_a_signal(tmp_path: Path, sig: signal.Signals, code: int, when: str) -> None:
    mission = tmp_path / "mission.yaml"
    mission.write_text(COURSE_A_QUICK)
    out = tmp_path / "run"
    proc = subprocess.Popen(_can_command(mission, out), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        events = out / "events.jsonl"
        _wait_for(lambda: events.exists() and when in events.read_text(), proc=proc)
        _wait_for(lambda: len(_rows(out / "telemetry.csv")) > 1 or proc.poll() is not None)
        time.sleep(0.3)  # a few ticks into that state
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, stderr.decode()[-2000:]
    assert b"Traceback" not in stderr
    doc = json.loads(stdout)
    _check_interrupted(out, doc, code)
    facts = log_facts(out)
    modes = [m for _, m in facts.commands]
    assert modes[-1] is Mode.BRAKE and modes[doc["ticks"]] is Mode.BRAKE
    assert all(m is not Mode.BRAKE for m in modes[: doc["ticks"]])


# ------------------------------------------------------------------ SIGKILL


def _summarize(out: Path) -> dict:
    proc = subprocess.run([sys.executable, "-m", "airo_mission.cli", "summarize", str(out), "--json"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert json.loads((out / "summary.json").read_text()) == doc
    return doc


def test_sigkill_on_the_sim_keeps_every_tick_up_to_the_last_flush(tmp_path: Path) -> None:
    mission = tmp_path / "long.yaml"
    mission.write_text(LONG_SIM)
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "airo_mission.cli", "dry-run", str(mission), "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    seen = 0
    try:
        def enough() -> bool:
            nonlocal seen
            seen = len(_rows(out / "telemetry.csv")) - 1
            return seen > 300

        _wait_for(enough)
        proc.kill()
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not (out / "summary.json").exists()
    text = (out / "telemetry.csv").read_text()
    complete = text[: text.rfind("\n") + 1].splitlines()
    # the same mission and seed in memory: the file on disk is an exact prefix of it
    full = execute(load_mission_text(LONG_SIM, str(mission)), record=False, seed=None)
    reference = without_run_columns("".join(full.telemetry_lines).splitlines())
    assert without_run_columns(complete) == reference[: len(complete)]  # but for each run's own run_id
    assert len(complete) - 1 >= seen - FLUSH_ROWS  # nothing seen on disk was lost, ≤ 1 s behind
    doc = _summarize(out)
    assert doc["result"] == "interrupted" and doc["exit_code"] == 137 and doc["rebuilt_after_crash"]
    assert doc["ticks"] == len(complete) - 1
    assert [s["result"] for s in doc["steps"]] == ["completed", "interrupted"]


@pytest.fixture(scope="module")
def killed_can_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A CAN run (emulator, real time) killed with SIGKILL about 2 s in."""
    tmp_path = tmp_path_factory.mktemp("killed-can")
    mission = tmp_path / "mission.yaml"
    mission.write_text(COURSE_A_QUICK)
    out = tmp_path / "run"
    proc = subprocess.Popen(_can_command(mission, out), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        _wait_for(lambda: len(_rows(out / "telemetry.csv")) > 41, proc=proc)
        proc.kill()
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        if proc.stderr is not None:
            proc.stderr.close()
    return out


@pytest.mark.slow
def test_sigkill_over_can_keeps_telemetry_and_summarize_rebuilds(killed_can_run: Path) -> None:
    out = killed_can_run
    assert not (out / "summary.json").exists()
    rows = [r for r in (out / "telemetry.csv").read_text().split("\n")[1:-1]]
    assert len(rows) >= 40 and all(len(r.split(",")) == len(COLUMNS) for r in rows)
    times = [float(r.split(",")[0]) for r in rows]
    assert times == sorted(times)
    doc = _summarize(out)
    assert doc["result"] == "interrupted" and doc["ticks"] == len(rows)
    assert doc["steps"][0]["result"] in ("completed", "interrupted")


@pytest.mark.slow
def test_sigkill_over_can_keeps_the_frame_log_up_to_the_last_flush(killed_can_run: Path) -> None:
    from airo_mission.backends.can.framelog import read_frames

    commands = [m for m in read_frames(killed_can_run) if not m.is_rx]
    assert len(commands) >= len(_rows(killed_can_run / "telemetry.csv")) - 1 - FLUSH_ROWS
