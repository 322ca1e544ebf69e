"""The replay backend on hand-written frame logs: ticks, staleness on log time, bad frames, errors."""

from __future__ import annotations

from pathlib import Path

import can
import pytest

from airo_mission.backends.base import BRAKE, Command, Mode, SensorFrame
from airo_mission.backends.can.framelog import FrameLog
from airo_mission.backends.can.protocol import (
    COMMAND_ID,
    DRIVE_ID,
    IMU_ID,
    JOINT_ID,
    STATUS_ID,
    AliveCounter,
    Protocol,
    command_signals,
)
from airo_mission.backends.replay.backend import ReplayBackend
from airo_mission.errors import BackendError, SensorFault

P = Protocol()
T0 = 1_700_000_000.0


class LogBuilder:
    """Writes a frame log the way the live backend does: a tick's rx frames, then its command."""

    def __init__(self, path: Path) -> None:
        self.log = FrameLog(path)
        self.counters = {fid: AliveCounter() for fid in (JOINT_ID, DRIVE_ID, IMU_ID, STATUS_ID, COMMAND_ID)}

    def rx(self, fid: int, t: float, signals: dict[str, float], *, corrupt: bool = False) -> None:
        data = bytearray(P.encode(fid, signals, self.counters[fid].next()))
        if corrupt:
            data[0] ^= 0x01
        self.log.write(can.Message(timestamp=T0 + t, arbitration_id=fid, data=data, is_extended_id=False, is_rx=True))

    def robot_period(self, t: float, k: int, *, joint: bool = True, corrupt_joint: bool = False) -> None:
        if joint:
            self.rx(JOINT_ID, t, {"Psi1": -34.0, "Psi2": -46.0 + 0.01 * k, "ModeEcho": 1}, corrupt=corrupt_joint)
        self.rx(DRIVE_ID, t, {"Odometry": 0.004 * k, "WheelSpeed": 0.08})
        self.rx(IMU_ID, t, {"RollAngle": 0.0})
        if k % 2 == 0:
            self.rx(STATUS_ID, t, {"FirmwareState": 2, "SupplyVoltage": 24.0})

    def command(self, t: float, command: Command) -> None:
        data = P.encode(COMMAND_ID, command_signals(command), self.counters[COMMAND_ID].next())
        self.log.write(can.Message(timestamp=T0 + t, arbitration_id=COMMAND_ID, data=data, is_extended_id=False, is_rx=False))

    def close(self) -> None:
        self.log.close()


DRIVE = Command(Mode.TORQUE, torque_nm=-1.0, wheel_speed_mps=0.08)


def test_one_frame_per_logged_tick(tmp_path: Path) -> None:
    b = LogBuilder(tmp_path / "frames.blf")
    for k in range(10):
        b.robot_period(0.05 * k, k)
        b.command(0.05 * k + 0.025, DRIVE)
    b.close()
    replay = ReplayBackend(tmp_path)  # a run directory works as well as the file
    with replay:
        frames = [replay.read() for _ in range(10)]
        with pytest.raises(BackendError, match="ended after 10 ticks"):
            replay.read()
        replay.send(BRAKE)
    assert [f.seq for f in frames] == list(range(10))
    assert [f.t_s for f in frames] == pytest.approx([0.05 * (k + 1) for k in range(10)])
    assert frames[3].psi2_deg == pytest.approx(-45.97)
    assert frames[9].odometry_m == pytest.approx(0.036)
    assert all(f.mode is Mode.TORQUE for f in frames)
    assert replay.commands == [BRAKE]  # ignored, recorded
    assert len(replay.logged_commands) == 10 and replay.logged_commands[0].mode is Mode.TORQUE
    assert replay.simulated_time


def test_bad_frames_are_skipped_and_staleness_is_judged_on_log_time(tmp_path: Path) -> None:
    b = LogBuilder(tmp_path / "frames.blf")
    for k in range(12):
        # From period 4 on every JointState arrives with a broken CRC.
        b.robot_period(0.05 * k, k, corrupt_joint=k >= 4)
        b.command(0.05 * k + 0.025, DRIVE)
    b.close()
    replay = ReplayBackend(tmp_path / "frames.blf", sensor_timeout_s=0.2)
    replay.open()
    ticks = []
    for _ in range(12):
        try:
            ticks.append(replay.read().psi2_deg)
        except SensorFault as fault:
            ticks.append(str(fault))
    assert ticks[:4] == pytest.approx([-46.0, -45.99, -45.98, -45.97])
    assert ticks[4:7] == pytest.approx([-45.97] * 3)  # newest valid value held within the timeout
    assert all(isinstance(t, str) and "JointState stale" in t for t in ticks[8:])
    assert replay.checker.stats.verdicts["bad_crc"] == 8


def test_missing_or_empty_logs_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(BackendError, match="no CAN frame log"):
        ReplayBackend(tmp_path / "nowhere")
    b = LogBuilder(tmp_path / "frames.blf")
    b.robot_period(0.0, 0)
    b.close()
    with pytest.raises(BackendError, match="no host ticks"):
        ReplayBackend(tmp_path).open()
    (tmp_path / "junk.blf").write_bytes(b"not a blf file at all")
    with pytest.raises(BackendError):
        ReplayBackend(tmp_path / "junk.blf").open()


def _grid_log(path: Path, periods: int, *, silent: range = range(0), no_commands: range = range(0)) -> None:
    """A log of ``periods`` host periods; in ``silent`` nothing is logged, in ``no_commands`` only the robot's frames."""
    b = LogBuilder(path)
    for k in range(periods):
        if k in silent:
            for fid in b.counters:  # the robot kept counting: those frames were sent, not logged
                if fid != COMMAND_ID:
                    b.counters[fid].next()
            continue
        b.robot_period(0.05 * k, k)
        if k not in no_commands:
            b.command(0.05 * k + 0.025, DRIVE)
    b.close()


def _read_all(replay: ReplayBackend) -> list[object]:
    out: list[object] = []
    with replay:
        for _ in range(len(replay.ticks)):
            try:
                out.append(replay.read())
            except SensorFault as fault:
                out.append(fault)
    return out


def test_a_silent_stretch_longer_than_the_sensor_timeout_replays_as_a_fault_on_the_logs_clock(tmp_path: Path) -> None:
    """issue 29 item 3: a 1.15 s hole in the log replayed as 'completed', its times 0.8 s early (counter wrap)."""
    _grid_log(tmp_path / "frames.blf", 60, silent=range(10, 33))  # 23 periods = 1.15 s with nothing logged
    replay = ReplayBackend(tmp_path, sensor_timeout_s=0.2)
    ticks = _read_all(replay)
    assert len(ticks) == 60  # the gap's ticks are closed on the period grid, not skipped
    faults = [t for t in ticks[10:33] if isinstance(t, SensorFault)]
    assert faults and "JointState stale" in str(faults[0]) and "gap in the frame log since t=0.450 s" in str(faults[0])
    assert all(isinstance(t, SensorFault) for t in ticks[14:33])  # stale from 0.2 s into the gap on
    (gap,) = replay.gaps
    assert (gap.start_s, gap.end_s, gap.missing_ticks, gap.robot_frames, gap.fault) == (0.45, 1.65, 23, 0, True)
    assert "no frames logged at all" in gap.describe() and "stale-sensor fault" in gap.describe()
    after = ticks[34]  # the first tick after the gap with a RobotStatus again (every other period)
    assert isinstance(after, SensorFrame)
    # 23 JointState frames were missed; the 4-bit counter says 7: the log's clock says which
    assert after.seq == 34 and after.t_s == pytest.approx(0.05 * 35)


def test_a_stretch_without_host_commands_replays_from_the_robots_frames(tmp_path: Path) -> None:
    """A log missing 4 s of host commands invented a stall: now the robot's frames close those ticks."""
    _grid_log(tmp_path / "frames.blf", 120, no_commands=range(20, 100))
    replay = ReplayBackend(tmp_path, sensor_timeout_s=0.2)
    ticks = _read_all(replay)
    assert len(ticks) == 120 and all(isinstance(t, SensorFrame) for t in ticks)
    frames = [t for t in ticks if isinstance(t, SensorFrame)]
    odometry = [f.odometry_m for f in frames]
    assert odometry == sorted(odometry) and max(b - a for a, b in zip(odometry, odometry[1:], strict=False)) < 0.0081
    (gap,) = replay.gaps
    assert gap.fault is False and gap.robot_frames > 0 and gap.missing_ticks == 80
    assert "no host commands logged" in gap.describe()


def test_one_late_tick_is_not_a_gap(tmp_path: Path) -> None:
    """Live overruns (a command 1.6 periods after the last; one tick skipped) replay with the live run's ticks."""
    b = LogBuilder(tmp_path / "frames.blf")
    for k in range(10):
        b.robot_period(0.05 * k, k)
        if k != 7:  # tick 7 skipped: 2 periods between logged commands
            b.command(0.05 * k + (0.055 if k == 4 else 0.025), DRIVE)
    b.close()
    replay = ReplayBackend(tmp_path)
    replay.load()
    assert len(replay.ticks) == 9 and replay.gaps == []
