"""The newest robot state, assembled from checked frames into a :class:`SensorFrame`.

Shared by the live ``can`` backend and the ``replay`` backend, so a replayed
log yields exactly the frames the live run saw. Time on the frame is the
robot's: ``seq`` counts JointState periods (lost frames included, from the
alive counter; 0 = the first one heard) and ``t_s = (seq + 1) * period_s`` (the first reading comes one period after start, as in simulation); staleness is judged on the
receiver's clock against ``sensor_timeout_s``.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass

from airo_mission.backends.base import FaultFlag, Mode, SensorFrame
from airo_mission.backends.can.checks import CheckResult
from airo_mission.backends.can.protocol import COUNTER_MODULO, DRIVE_ID, IMU_ID, JOINT_ID, STATUS_ID
from airo_mission.errors import StaleSensorError

__all__ = ["StateAssembler", "RobotStatus", "STREAM_NAMES"]

_NAMES = {JOINT_ID: "JointState", DRIVE_ID: "DriveState", IMU_ID: "ImuState", STATUS_ID: "RobotStatus"}
#: the robot→host messages by id, as the session start names them
STREAM_NAMES = dict(_NAMES)


@dataclass(frozen=True, slots=True)
class RobotStatus:
    """The last RobotStatus frame, decoded."""

    faults: FaultFlag
    firmware_state: int
    supply_v: float
    robot_time_s: float
    #: faults whose cause is present now (a fault reset cannot clear these yet); WATCHDOG never
    active: FaultFlag = FaultFlag.NONE


class StateAssembler:
    """Keeps the newest valid value of each robot→host message and when it came."""

    def __init__(self, period_s: float, sensor_timeout_s: float, status_cycle_s: float = 0.1, *,
                 wraps_from_clock: bool = False) -> None:
        self.period_s = period_s
        #: count whole alive-counter wraps from the receive times (replay: the log's bus time stamps)
        self.wraps_from_clock = wraps_from_clock
        self.sensor_timeout_s = sensor_timeout_s
        # The heartbeat is slower than the sensors: allow 2.5 of its periods.
        self.status_timeout_s = max(sensor_timeout_s, 2.5 * status_cycle_s)
        self.seq = -1
        self._signals: dict[int, dict[str, float]] = {}
        self._rx_time: dict[int, float] = {}
        self.status: RobotStatus | None = None
        #: valid frames taken in, per id (the session start's stream check)
        self.valid_frames: collections.Counter[int] = collections.Counter()
        #: the last rejection per robot→host id (e.g. ``JointState.Psi2 = 260 outside [-250, 250]``)
        self.last_rejection: dict[int, str] = {}

    def apply(self, result: CheckResult, rx_time_s: float) -> None:
        """Take one checked frame (bad ones are ignored) received at ``rx_time_s``."""
        fid = result.frame_id
        if not result.ok or result.signals is None:
            if fid in _NAMES and result.detail:
                self.last_rejection[fid] = f"{result.verdict.value}: {result.detail}"
            return
        self.valid_frames[fid] += 1
        self._signals[fid] = result.signals
        if fid == JOINT_ID:
            self.seq = 0 if self.seq < 0 else self.seq + self._joint_periods(result.lost, rx_time_s)
        self._rx_time[fid] = rx_time_s
        if fid == STATUS_ID:
            s = result.signals
            flags = FaultFlag.NONE
            if s["FaultOverTorque"]:
                flags |= FaultFlag.OVER_TORQUE
            if s["FaultSensorRange"]:
                flags |= FaultFlag.SENSOR_RANGE
            if s["FaultWatchdog"]:
                flags |= FaultFlag.WATCHDOG
            if s["FaultSupply"]:
                flags |= FaultFlag.SUPPLY
            active = FaultFlag.NONE
            if s.get("ActiveOverTorque"):
                active |= FaultFlag.OVER_TORQUE
            if s.get("ActiveSensorRange"):
                active |= FaultFlag.SENSOR_RANGE
            if s.get("ActiveSupply"):
                active |= FaultFlag.SUPPLY
            self.status = RobotStatus(
                flags, int(s["FirmwareState"]), s["SupplyVoltage"], s["RobotTime"], active
            )

    def _joint_periods(self, counter_lost: int, rx_time_s: float) -> int:
        """JointState periods since the last one: the counter's count, plus the whole wraps the clock saw.

        The 4-bit alive counter wraps every 16 frames, so 23 lost frames read
        as 7 (issue 29: after a 1.15 s gap a replay's times were 0.8 s
        early). With ``wraps_from_clock`` the receive times say how many
        periods passed, and the count kept is the counter's plus the number
        of whole wraps closest to that, so jitter (far below 8 periods) never
        changes it. Only for the log's bus time stamps (taken as frames
        arrive): the live host's receive times come in batches after a slow
        tick and would add wraps that never happened.
        """
        steps = counter_lost + 1
        last_s = self._rx_time.get(JOINT_ID)
        if not self.wraps_from_clock or last_s is None or self.period_s <= 0:
            return steps
        turns = round(((rx_time_s - last_s) / self.period_s - steps) / COUNTER_MODULO)
        return steps + COUNTER_MODULO * max(0, turns)

    def complete(self) -> bool:
        """True once every robot→host message has been seen."""
        return all(fid in self._signals for fid in _NAMES)

    def last_rx_time(self, frame_id: int) -> float | None:
        return self._rx_time.get(frame_id)

    def check_fresh(self, now_s: float) -> None:
        """StaleSensorError if any message is missing or older than its timeout."""
        for fid, name in _NAMES.items():
            limit = self.status_timeout_s if fid == STATUS_ID else self.sensor_timeout_s
            rx = self._rx_time.get(fid)
            if rx is None:
                raise StaleSensorError(f"no valid {name} frame received yet")
            age = now_s - rx
            if age > limit:
                raise StaleSensorError(f"{name} stale: last valid frame {age:.3f} s ago (timeout {limit:g} s)")

    def snapshot(self, now_s: float) -> SensorFrame:
        """The newest state as a SensorFrame; StaleSensorError when stale (see check_fresh)."""
        self.check_fresh(now_s)
        joint = self._signals[JOINT_ID]
        drive = self._signals[DRIVE_ID]
        imu = self._signals[IMU_ID]
        assert self.status is not None
        return SensorFrame(
            t_s=round((self.seq + 1) * self.period_s, 9),
            seq=self.seq,
            psi1_deg=joint["Psi1"],
            psi2_deg=joint["Psi2"],
            odometry_m=drive["Odometry"],
            wheel_speed_mps=drive["WheelSpeed"],
            roll_deg=imu["RollAngle"],
            mode=Mode(int(joint["ModeEcho"])),
            faults=self.status.faults,
        )
