"""The session start in one process (virtual bus): latched faults, the FaultReset, the stream check.

The emulator stays up between two host sessions, as a powered robot does.
Bugs that fail these: an emulator that clears a fault whose cause is still
there, or clears the watchdog on the next command by itself; a host that
opens on a latched fault, or reports it as an enum repr; a stream check
that passes on a railed sensor.
"""

from __future__ import annotations

import threading
import time

import can
import pytest

from airo_mission.backends.base import Command, FaultFlag, Mode
from airo_mission.backends.can.backend import CanBackend
from airo_mission.backends.can.emulator import Emulator, FirmwareState
from airo_mission.backends.can.session import probe_robot
from airo_mission.backends.can.sil import build_sim, unique_channel
from airo_mission.backends.fault_text import advise_faults, describe_faults
from airo_mission.errors import BackendError
from airo_mission.mission.loader import load_pipe
from airo_mission.mission.model import SimOptions
from airo_mission.robot.params import RobotParams

ROBOT = RobotParams()


def _emulator(channel: str, watchdog_s: float = 0.2, **sim_options: object) -> Emulator:
    pipe = load_pipe("courses/A")
    sim = build_sim(pipe, ROBOT, options=SimOptions(**sim_options))  # type: ignore[arg-type]
    return Emulator(can.Bus(interface="virtual", channel=channel), sim, ROBOT, watchdog_s=watchdog_s).start()


def _host(channel: str, **kwargs: object) -> CanBackend:
    return CanBackend(ROBOT, bus=can.Bus(interface="virtual", channel=channel), **kwargs)  # type: ignore[arg-type]


def _drive(channel: str) -> None:
    host = _host(channel)
    host.open()
    for _ in range(10):
        host.read()
        host.send(Command(Mode.TORQUE, torque_nm=-1.0, wheel_speed_mps=0.08))
        time.sleep(0.05)
    host.close()


def _drive_then_go_quiet(channel: str) -> None:
    _drive(channel)
    time.sleep(0.5)  # longer than the robot's 0.2 s watchdog


def test_a_latched_watchdog_is_refused_in_words_then_cleared_by_a_reset() -> None:
    channel = unique_channel("test-session")
    emulator = _emulator(channel)
    try:
        _drive_then_go_quiet(channel)
        run_backend = _host(channel)
        with pytest.raises(BackendError) as refused:
            run_backend.open()  # a run's backend: nothing sent on a latched fault
        assert "WATCHDOG (no host command came for 0.2 s" in str(refused.value)
        assert "FaultFlag" not in str(refused.value) and "--clear-faults" in str(refused.value)
        asked: list[tuple[FaultFlag, FaultFlag]] = []
        found = probe_robot(_host(channel), lambda latched, clearable: asked.append((latched, clearable)) or True)
        assert asked == [(FaultFlag.WATCHDOG, FaultFlag.WATCHDOG)]
        assert found.ok and found.cleared == FaultFlag.WATCHDOG and not found.still_latched
        assert found.status.firmware_state == FirmwareState.READY
        assert all(s.problem is None for s in found.streams), found.streams
        # the next session opens and drives
        host = _host(channel)
        host.open()
        start = host.read().odometry_m
        for _ in range(10):
            frame = host.read()
            host.send(Command(Mode.TORQUE, torque_nm=-1.0, wheel_speed_mps=0.08))
            time.sleep(0.05)
        assert not frame.faults and frame.odometry_m > start + 0.02
        host.close()
    finally:
        emulator.stop()
    assert emulator.stats.fault_resets == 1 and emulator.stats.faults_cleared == int(FaultFlag.WATCHDOG)


def test_a_session_start_right_after_a_run_waits_for_the_watchdog_and_clears_it() -> None:
    """The robot still RUNNING when the next session looks (its watchdog not tripped yet, here 1 s).

    A session start that took that as "no fault" left the robot armed by the
    previous host: its watchdog tripped after the check, and the run's own
    backend was refused (the resume against a robot that stayed up).
    """
    channel = unique_channel("test-session-armed")
    emulator = _emulator(channel, watchdog_s=1.0)
    try:
        _drive(channel)
        asked: list[tuple[FaultFlag, FaultFlag]] = []
        found = probe_robot(_host(channel), lambda latched, clearable: asked.append((latched, clearable)) or True)
        assert asked == [(FaultFlag.WATCHDOG, FaultFlag.WATCHDOG)]
        assert found.ok and found.cleared == FaultFlag.WATCHDOG and not found.still_running
        time.sleep(1.5)  # longer than the robot's watchdog: a robot left armed would latch it now
        host = _host(channel)
        host.open()  # a run's backend refuses a latched fault
        assert not host.read().faults
        host.close()
    finally:
        emulator.stop()


def test_a_robot_another_host_drives_is_not_touched() -> None:
    channel = unique_channel("test-session-busy")
    emulator = _emulator(channel)
    driver = _host(channel)
    driver.open()
    stop = threading.Event()

    def drive() -> None:
        while not stop.is_set():
            driver.read()
            driver.send(Command(Mode.TORQUE, torque_nm=0.0, wheel_speed_mps=0.0))
            time.sleep(0.05)

    thread = threading.Thread(target=drive, daemon=True)
    thread.start()
    try:
        time.sleep(0.3)
        found = probe_robot(_host(channel), lambda latched, clearable: True, brake_wait_s=1.0)
    finally:
        stop.set()
        thread.join(2.0)
        driver.close()
        emulator.stop()
    assert found.still_running and not found.ok and emulator.stats.fault_resets == 0
    assert "the robot is RUNNING: it still follows another host's commands" in "\n".join(found.problems())


def test_a_reset_leaves_a_fault_whose_cause_is_still_there() -> None:
    channel = unique_channel("test-session-torque")
    emulator = _emulator(channel, faults=[{"kind": "torque_spike", "at_s": 0.0}])
    try:
        found = probe_robot(_host(channel), lambda latched, clearable: True)
    finally:
        emulator.stop()
    assert found.latched_before & FaultFlag.OVER_TORQUE
    assert found.status.active & FaultFlag.OVER_TORQUE  # the robot says the cause is present
    assert found.still_latched & FaultFlag.OVER_TORQUE and not found.ok
    assert emulator.stats.faults_cleared & int(FaultFlag.OVER_TORQUE) == 0
    problems = "\n".join(found.problems())
    assert "OVER_TORQUE: the middle joint's torque went over its continuous limit" in problems


def test_a_railed_sensor_is_named_when_the_session_starts() -> None:
    channel = unique_channel("test-session-range")
    emulator = _emulator(channel, faults=[{"kind": "out_of_range", "at_s": 0.0}])
    try:
        with pytest.raises(BackendError) as refused:
            probe_robot(_host(channel, open_timeout_s=0.5), lambda latched, clearable: True)
    finally:
        emulator.stop()
    assert "sent no valid JointState (out_of_range: JointState.Psi2 = 300 outside [-250, 250])" in str(refused.value)


def test_every_fault_bit_has_words() -> None:
    for flag in (FaultFlag.OVER_TORQUE, FaultFlag.SENSOR_RANGE, FaultFlag.WATCHDOG, FaultFlag.SUPPLY):
        (line,) = advise_faults(flag)
        assert line.startswith(flag.name + ": ") and "A fault reset clears it" in line
    assert describe_faults(FaultFlag.NONE) == "none"
    assert describe_faults(FaultFlag.WATCHDOG | FaultFlag.SUPPLY).count(";") == 1
    assert "bit 5" in describe_faults(1 << 5)


def test_operating_doc_lists_every_fault_in_the_same_words() -> None:
    from pathlib import Path

    from airo_mission.backends.fault_text import FAULT_TEXT

    doc = (Path(__file__).resolve().parents[1] / "docs" / "operating.md").read_text(encoding="utf-8")
    for text in FAULT_TEXT.values():
        assert f"| `{text.name}` | {text.meaning} |" in doc, text.name
