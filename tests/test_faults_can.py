"""Fault matrix, CAN column (docs/faults.md): every row over the real protocol on python-can's virtual bus.

The host (``CanBackend``) talks to the robot emulator (which wraps the
simulator) through DBC frames with counters and CRCs; sensor faults are
injected into the emulated robot's simulator (``FaultInjection``), link
faults with the fault-injecting bus (``FaultyBus``) on the host's side of
the link. Each run is a short straight in real time (≤ 2.1 s). Checked: the
outcome and event, the BRAKE command frame right after the last recorded
tick (from the frame log), complete telemetry and summary.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import can
import pytest
from can_helpers import log_facts, straight_mission, write_mission
from test_faults_sim import FAULT_TICK, TIMEOUT_TICKS, check_complete_run

from airo_mission.backends.base import Mode
from airo_mission.backends.can.backend import CanBackend
from airo_mission.backends.can.emulator import Emulator
from airo_mission.backends.can.faults import FaultPlan
from airo_mission.backends.can.sil import SilCanBackend, build_sim, unique_channel
from airo_mission.engine.session import RunResult, execute
from airo_mission.mission.model import FaultInjection, SimOptions

pytestmark = pytest.mark.slow

SEED = 1


def run_can(
    tmp_path: Path,
    *,
    sim_faults: list[FaultInjection] | None = None,
    host_faults: FaultPlan | None = None,
    distance_m: float = 0.16,
) -> tuple[RunResult, SilCanBackend]:
    loaded = write_mission(tmp_path, straight_mission(distance_m))
    sim = build_sim(loaded.pipe, loaded.robot, seed=SEED, options=SimOptions(seed=SEED, faults=sim_faults or []))
    run_dir = tmp_path / "run"
    backend = SilCanBackend(loaded.robot, sim, run_dir=run_dir, host_faults=host_faults)
    return execute(loaded, backend=backend, out_dir=run_dir, seed=SEED), backend


def check_brake_frames(result: RunResult) -> None:
    """The HostCommand frames: the run's own commands, then BRAKE from the faulting tick on."""
    assert result.run_dir is not None
    modes = [mode for _, mode in log_facts(result.run_dir).commands]
    ticks = result.summary["ticks"]
    assert len(modes) >= ticks + 1
    assert all(m is not Mode.BRAKE for m in modes[:ticks])
    assert modes[ticks] is Mode.BRAKE, f"command after the last tick: {modes[ticks].name}"
    assert all(m is Mode.BRAKE for m in modes[ticks:])


def _fault(result: RunResult) -> dict[str, Any]:
    return next(e for e in result.events if e["event"] == "fault")


def _sim_fault(kind: str, duration_s: float = 1.0) -> list[FaultInjection]:
    return [FaultInjection(kind=kind, at_s=1.0, duration_s=duration_s)]  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kind", "event_kind", "reason_has"),
    [
        ("out_of_range", "robot_fault", "SENSOR_RANGE"),  # frames rejected, then the robot's own flag
        ("nan", "robot_fault", "SENSOR_RANGE"),  # sent railed by the firmware, same path
        ("torque_spike", "over_torque", "over the limit"),
    ],
)
def test_sensor_faults_over_can(tmp_path: Path, kind: str, event_kind: str, reason_has: str) -> None:
    result, backend = run_can(tmp_path, sim_faults=_sim_fault(kind))
    check_complete_run(result, result_name="faulted", exit_code=3)
    fault = _fault(result)
    assert fault["kind"] == event_kind and reason_has in fault["reason"], fault
    # detected within two ticks of the robot's 20th period, whatever the phase of host and robot
    assert result.summary["ticks"] + 1 <= FAULT_TICK + 2 + 1
    check_brake_frames(result)


def test_a_frozen_reading_with_live_counters_is_a_stuck_sensor_fault(tmp_path: Path) -> None:
    """The emulator keeps counting while the value freezes: the host sees fresh frames that do not move.

    An analog potentiometer never repeats its reading exactly, so after
    ``safety.stuck_sensor_s`` (0.5 s = 10 frames) of identical readings the
    run faults and brakes, instead of waiting for the straight step's stall
    check (1 s) to abort it.
    """
    result, _ = run_can(tmp_path, sim_faults=_sim_fault("freeze"))
    check_complete_run(result, result_name="faulted", exit_code=3)
    fault = _fault(result)
    assert fault["kind"] == "sensor_stuck" and "stuck potentiometer" in fault["reason"], fault
    # the frozen value is the last good one, from the robot's 19th or 20th period; 0.5 s of it
    # is ~10 frames later (a tick or two of host/robot phase), long before the 1 s stall check
    assert FAULT_TICK + 7 <= result.summary["ticks"] <= FAULT_TICK + 12
    check_brake_frames(result)


def test_a_stuck_sensor_check_can_be_turned_off(tmp_path: Path) -> None:
    """``stuck_sensor_s: null`` (for sensors that can hold a value): the stall check is then what stops it."""
    text = straight_mission(0.16).replace("safety: {", "safety: {stuck_sensor_s: null, ")
    loaded = write_mission(tmp_path, text)
    assert loaded.mission.safety.stuck_sensor_s is None
    sim = build_sim(loaded.pipe, loaded.robot, seed=SEED,
                    options=SimOptions(seed=SEED, faults=_sim_fault("freeze")))
    run_dir = tmp_path / "run"
    backend = SilCanBackend(loaded.robot, sim, run_dir=run_dir)
    result = execute(loaded, backend=backend, out_dir=run_dir, seed=SEED)
    check_complete_run(result, result_name="aborted", exit_code=1)
    assert "stalled" in result.summary["reason"]
    modes = [m for _, m in log_facts(result.run_dir).commands]  # type: ignore[arg-type]
    assert modes[result.summary["ticks"]] is Mode.BRAKE


def test_a_short_link_loss_is_tolerated(tmp_path: Path) -> None:
    plan = FaultPlan(drop_rate=1.0, start_s=1.0, duration_s=0.1)
    result, backend = run_can(tmp_path, host_faults=plan)
    check_complete_run(result, result_name="completed", exit_code=0)
    assert backend.link_stats()["lost_frames"] > 0  # the loss happened and was counted


@pytest.mark.parametrize(
    "how",
    ["link", "robot_silent"],
)
def test_a_long_communication_loss_faults(tmp_path: Path, how: str) -> None:
    if how == "link":
        result, _ = run_can(tmp_path, host_faults=FaultPlan(drop_rate=1.0, start_s=1.0, duration_s=1.0))
    else:
        result, _ = run_can(tmp_path, sim_faults=_sim_fault("comm_loss"))
    check_complete_run(result, result_name="faulted", exit_code=3)
    assert "stale" in _fault(result)["reason"]
    assert result.summary["ticks"] <= FAULT_TICK + TIMEOUT_TICKS + 4
    check_brake_frames(result)


def test_a_long_link_loss_is_reported_as_stale_sensor(tmp_path: Path) -> None:
    result, _ = run_can(tmp_path, host_faults=FaultPlan(drop_rate=1.0, start_s=1.0, duration_s=1.0))
    assert _fault(result)["kind"] == "stale_sensor"


@pytest.mark.parametrize(
    ("plan", "verdict"),
    [
        (FaultPlan(corrupt_crc_rate=0.05, seed=3), "bad_crc"),
        (FaultPlan(stale_counter_rate=0.15, seed=3), "counter_repeat"),
        (FaultPlan(unknown_id_rate=0.3, seed=3), "unknown_id"),
    ],
    ids=["crc", "counter", "unknown-id"],
)
def test_sporadic_bus_errors_are_counted_and_tolerated(tmp_path: Path, plan: FaultPlan, verdict: str) -> None:
    result, backend = run_can(tmp_path, host_faults=plan)
    check_complete_run(result, result_name="completed", exit_code=0)
    assert backend.link_stats()["verdicts"].get(verdict, 0) > 0


def test_a_burst_of_bad_frames_faults(tmp_path: Path) -> None:
    result, backend = run_can(tmp_path, host_faults=FaultPlan(corrupt_crc_rate=1.0, start_s=1.0, duration_s=1.0))
    check_complete_run(result, result_name="faulted", exit_code=3)
    assert "stale" in _fault(result)["reason"]
    assert backend.link_stats()["verdicts"]["bad_crc"] >= 3
    check_brake_frames(result)


def test_lost_commands_trip_the_robots_watchdog(tmp_path: Path) -> None:
    result, backend = run_can(tmp_path, host_faults=FaultPlan(tx_drop_rate=1.0, start_s=1.0, duration_s=1.0))
    check_complete_run(result, result_name="faulted", exit_code=3)
    fault = _fault(result)
    assert fault["kind"] == "robot_fault" and "WATCHDOG" in fault["reason"]
    assert backend.emulator is None  # stopped with the backend


class SendErrorBus(can.BusABC):
    """The real virtual bus, except that chosen sends raise as a bus-off controller's would."""

    def __init__(self, inner: can.BusABC, failing: Callable[[int], bool]) -> None:
        self.inner = inner
        self.failing = failing
        self.sends = 0
        super().__init__(channel=inner.channel_info)
        self.channel_info = f"send-errors({inner.channel_info})"

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        return self.inner.recv(timeout=timeout), False

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.sends += 1
        if self.failing(self.sends):
            raise can.CanOperationError(f"injected: transmit buffer full (send {self.sends})")
        self.inner.send(msg, timeout)

    def shutdown(self) -> None:
        super().shutdown()
        self.inner.shutdown()


def run_with_send_errors(
    tmp_path: Path, failing: Callable[[int], bool], *, linger_s: float = 0.0
) -> tuple[RunResult, Emulator]:
    loaded = write_mission(tmp_path, straight_mission(0.16))
    channel = unique_channel("faults")
    robot_bus = can.Bus(interface="virtual", channel=channel)
    host_bus = SendErrorBus(can.Bus(interface="virtual", channel=channel), failing)
    emulator = Emulator(robot_bus, build_sim(loaded.pipe, loaded.robot, seed=SEED), loaded.robot).start()
    try:
        backend = CanBackend(loaded.robot, bus=host_bus, sensor_timeout_s=0.2, run_dir=tmp_path / "run")
        result = execute(loaded, backend=backend, out_dir=tmp_path / "run", seed=SEED)
        time.sleep(linger_s)  # e.g. long enough for the robot's 0.2 s watchdog
    finally:
        emulator.stop()
        robot_bus.shutdown()
        host_bus.shutdown()
    return result, emulator


def test_transient_send_errors_are_retried_on_the_next_tick(tmp_path: Path) -> None:
    result, emulator = run_with_send_errors(tmp_path, lambda n: n in (20, 21))  # two in a row
    check_complete_run(result, result_name="completed", exit_code=0)
    assert emulator.stats.watchdog_trips == 0  # 2 lost commands = 0.1 s, under the 0.2 s watchdog


def test_persistent_send_errors_fault_and_the_robots_watchdog_brakes(tmp_path: Path) -> None:
    result, emulator = run_with_send_errors(tmp_path, lambda n: n >= 20, linger_s=0.4)
    check_complete_run(result, result_name="faulted", exit_code=3)
    fault = _fault(result)
    assert fault["kind"] == "backend_error" and "3 times in a row" in fault["reason"]
    assert result.summary["ticks"] == 21  # sends 20 and 21 failed quietly, the 22nd raised
    assert any(e["event"] == "brake_send_failed" for e in result.events)
    assert emulator.stats.watchdog_trips >= 1  # the host could not brake it: the robot did


def test_a_short_freeze_over_can_is_tolerated(tmp_path: Path) -> None:
    result, _ = run_can(tmp_path, sim_faults=_sim_fault("freeze", 0.1))
    check_complete_run(result, result_name="completed", exit_code=0)
