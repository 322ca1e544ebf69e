"""Fault matrix, simulator column (docs/faults.md): every row driven through the real SimBackend.

Each fault is injected with the sim's ``FaultInjection`` at 1.0 s (tick 20)
of a straight run. A thin wrapper around the real backend records at which
read each command went out, so "BRAKE within two ticks of the fault" is
checked on the commands themselves; the run directory is checked for
complete telemetry (one row per tick up to the fault), the fault event and a
summary that says faulted.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import pytest

from airo_mission.backends.base import BRAKE, Backend, Command, Mode, SensorFrame
from airo_mission.backends.sim.backend import SimBackend
from airo_mission.engine.session import RunResult, execute
from airo_mission.mission.loader import LoadedMission, load_mission_text

PERIOD_S = 0.05
FAULT_AT_S = 1.0
FAULT_TICK = round(FAULT_AT_S / PERIOD_S)  # the read whose frame is at 1.0 s
TIMEOUT_S = 0.2
TIMEOUT_TICKS = round(TIMEOUT_S / PERIOD_S)

MISSION = """\
version: 1
name: fault-{name}
pipe: courses/A
backend:
  sim:
    seed: 3
    faults: [{faults}]
control: {{torque_nm: -1.0, speed_mps: 0.05}}
safety: {{sensor_timeout_s: {timeout}}}
steps:
  - straight: {{distance_m: 0.2}}
"""


class CommandLog(Backend):
    """The real backend, with every command sent noted next to the number of reads so far."""

    def __init__(self, inner: Backend) -> None:
        self.inner = inner
        self.period_s = inner.period_s
        self.simulated_time = inner.simulated_time
        self.reads = 0
        self.sent: list[tuple[int, Command]] = []

    def open(self) -> None:
        self.inner.open()

    def read(self) -> SensorFrame:
        self.reads += 1
        return self.inner.read()

    def send(self, command: Command) -> None:
        self.sent.append((self.reads, command))
        self.inner.send(command)

    def safe_stop(self) -> None:
        self.sent.append((self.reads, BRAKE))
        self.inner.safe_stop()

    def close(self) -> None:
        self.inner.close()

    def ground_truth(self) -> dict[str, Any] | None:
        return self.inner.ground_truth()


def sim_mission(tmp_path: Path, name: str, kind: str | None, duration_s: float = 1e9) -> LoadedMission:
    faults = "" if kind is None else f"{{kind: {kind}, at_s: {FAULT_AT_S}, duration_s: {duration_s}}}"
    text = MISSION.format(name=name, faults=faults, timeout=TIMEOUT_S)
    return load_mission_text(text, str(tmp_path / f"{name}.yaml"))


def run_sim(tmp_path: Path, loaded: LoadedMission) -> tuple[RunResult, CommandLog]:
    spec = loaded.mission.backend
    log = CommandLog(SimBackend(loaded.pipe, loaded.robot, spec.options, control_torque_nm=-1.0))
    result = execute(loaded, backend=log, out_dir=tmp_path / "run", seed=3)
    return result, log


def check_complete_run(result: RunResult, *, result_name: str, exit_code: int) -> list[dict[str, Any]]:
    """The run directory holds every tick, the events and a summary that agrees; returns the rows."""
    run_dir = result.run_dir
    assert run_dir is not None
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["result"] == result_name and summary["exit_code"] == exit_code, summary["reason"]
    with open(run_dir / "telemetry.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == summary["ticks"] == result.summary["ticks"]
    times = [float(r["t_s"]) for r in rows]
    assert times == sorted(times), "telemetry rows out of order"
    assert all(r["mode"] != "BRAKE" for r in rows), "the run braked before its end"
    events = [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()]
    assert events == result.events
    final = [e for e in events if e["event"] == "transition"][-1]
    assert final["to"] == result_name
    if result_name == "faulted":
        fault = next(e for e in events if e["event"] == "fault")
        assert times[-1] <= fault["t_s"] + 1e-9
    return rows


def first_brake(log: CommandLog) -> tuple[int, int]:
    """(index among sends, read count) of the first BRAKE command."""
    for i, (reads, command) in enumerate(log.sent):
        if command.mode is Mode.BRAKE:
            return i, reads
    raise AssertionError("no BRAKE command was sent")


@pytest.mark.parametrize(
    ("kind", "event_kind", "detect_ticks"),
    [
        ("out_of_range", "sensor_out_of_range", 0),
        ("nan", "sensor_nan", 0),
        ("torque_spike", "over_torque", 0),
        ("freeze", "stale_sensor", TIMEOUT_TICKS + 1),  # stale only once the timeout has passed
    ],
)
def test_sensor_faults_brake_within_two_ticks(tmp_path: Path, kind: str, event_kind: str, detect_ticks: int) -> None:
    result, log = run_sim(tmp_path, sim_mission(tmp_path, kind, kind))
    check_complete_run(result, result_name="faulted", exit_code=3)
    fault = next(e for e in result.events if e["event"] == "fault")
    assert fault["kind"] == event_kind, fault
    index, reads = first_brake(log)
    assert index == result.summary["ticks"], "BRAKE was not the command of the faulting tick"
    assert reads - FAULT_TICK <= detect_ticks + 2, f"BRAKE {reads - FAULT_TICK} ticks after the fault"
    assert log.inner.firmware.mode is Mode.BRAKE  # type: ignore[attr-defined]


def test_a_short_freeze_is_tolerated(tmp_path: Path) -> None:
    result, log = run_sim(tmp_path, sim_mission(tmp_path, "short-freeze", "freeze", 0.1))
    check_complete_run(result, result_name="completed", exit_code=0)
    assert not [e for e in result.events if e["event"] == "fault"]


def test_a_long_communication_loss_faults_and_brakes(tmp_path: Path) -> None:
    result, log = run_sim(tmp_path, sim_mission(tmp_path, "comm-long", "comm_loss", 1.0))
    check_complete_run(result, result_name="faulted", exit_code=3)
    fault = next(e for e in result.events if e["event"] == "fault")
    assert fault["kind"] == "stale_sensor" and "communication lost" in fault["reason"]
    index, reads = first_brake(log)
    assert index == result.summary["ticks"]
    assert reads - FAULT_TICK <= TIMEOUT_TICKS + 2


def test_a_short_communication_loss_is_tolerated(tmp_path: Path) -> None:
    result, log = run_sim(tmp_path, sim_mission(tmp_path, "comm-short", "comm_loss", 0.1))
    assert result.result == "completed", result.summary["reason"]
    check_complete_run(result, result_name="completed", exit_code=0)
    names = [e["event"] for e in result.events]
    assert names.index("frames_lost") < names.index("frames_resumed")
    assert [c.mode for _, c in log.sent].index(Mode.BRAKE) == len(log.sent) - 1  # BRAKE only at the end


def test_no_fault_no_brake_until_the_end(tmp_path: Path) -> None:
    """The control case: the same run without a fault completes and brakes once, at its end."""
    result, log = run_sim(tmp_path, sim_mission(tmp_path, "none", None))
    rows = check_complete_run(result, result_name="completed", exit_code=0)
    index, _ = first_brake(log)
    assert index == len(rows) and len(log.sent) == len(rows) + 1
