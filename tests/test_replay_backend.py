"""The replay backend on hand-written frame logs: ticks, staleness on log time, bad frames, errors."""

from __future__ import annotations

from pathlib import Path

import can
import pytest

from airo_mission.backends.base import BRAKE, Command, Mode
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
