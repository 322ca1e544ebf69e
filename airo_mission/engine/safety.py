"""Checks every frame must pass before a step may act on it; a failure is a SensorFault.

Stale frames (sequence number or time not advancing for longer than
``safety.sensor_timeout_s`` on the runner's clock), NaN or out-of-range
potentiometer readings, a stuck potentiometer (the exact same reading in
fresh frames for ``safety.stuck_sensor_s``, on backends whose sensors are
noisy: a frozen value behind a live firmware whose alive counters still run),
a joint torque over ``safety.max_joint_torque_nm``, and fault bits the robot
itself reports. These are faults, not outcomes: the runner brakes in the
same tick.
"""

from __future__ import annotations

import math
from math import isfinite

from airo_mission.backends.base import SensorFrame
from airo_mission.backends.fault_text import describe_faults
from airo_mission.errors import BackendError, SensorFault, StaleSensorError
from airo_mission.mission.model import Safety
from airo_mission.robot.params import RobotParams

__all__ = ["SafetyMonitor", "FaultKind", "SensorCheckFault", "classify_fault"]


class FaultKind:
    """Event names of faults (``events.jsonl`` and the summary's ``reason``)."""

    STALE = "stale_sensor"
    NAN = "sensor_nan"
    RANGE = "sensor_out_of_range"
    STUCK = "sensor_stuck"
    OVER_TORQUE = "over_torque"
    ROBOT = "robot_fault"
    BACKEND = "backend_error"
    SENSOR = "sensor_fault"
    EXCEPTION = "exception"
    RECORDING = "recording_failed"
    #: a tick (a plugin's call in it) did not return within its real-time deadline (engine/watchdog.py)
    OVERRUN = "tick_overrun"


class SensorCheckFault(SensorFault):
    """A SensorFault with the fault's event name attached."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


class SafetyMonitor:
    """Per-frame checks; ``check`` raises :class:`SensorCheckFault`, else returns None."""

    def __init__(self, safety: Safety, robot: RobotParams, *, noisy_sensors: bool = False) -> None:
        self.timeout_s = safety.sensor_timeout_s
        # an analog pot never repeats its exact reading; a noise-free source may
        self.stuck_s = safety.stuck_sensor_s if noisy_sensors else None
        self.max_torque_nm = safety.max_joint_torque_nm
        # ψ2 covers the joint's mechanical range (eq. 2); ψ1 also the spring
        # twist the peak torque can cause (eqs 1, 3, 4). A small margin keeps
        # noise at the end stops from faulting.
        twist_deg = robot.peak_torque_nm / robot.sea_stiffness_nm_per_deg
        margin_deg = 5.0
        self.psi2_range = (
            robot.pot2_gear_ratio * robot.middle_joint_min_deg - margin_deg,
            robot.pot2_gear_ratio * robot.middle_joint_max_deg + margin_deg,
        )
        self.psi1_range = (
            robot.pot1_gear_ratio * (robot.middle_joint_min_deg - twist_deg) - margin_deg,
            robot.pot1_gear_ratio * (robot.middle_joint_max_deg + twist_deg) + margin_deg,
        )
        # the ranges' bounds as plain attributes: check() runs every tick, unpacking two tuples costs there
        (self._lo1, self._hi1), (self._lo2, self._hi2) = self.psi1_range, self.psi2_range
        self._last_seq: int | None = None
        self._last_t_s = -math.inf
        self._fresh_at_s: float | None = None
        # per pot, the current run of equal readings: the reading and the frame time it was first seen
        # (four floats, not a list of pairs: no tuple is built per tick)
        self._same1, self._since1 = math.nan, 0.0
        self._same2, self._since2 = math.nan, 0.0

    @property
    def fresh_at_s(self) -> float | None:
        """Clock time of the last fresh frame (None before the first)."""
        return self._fresh_at_s

    def check_no_frame(self, now_s: float, cause: str) -> None:
        """A tick without a frame (the backend's read failed): stale fault once the timeout has passed."""
        if self._fresh_at_s is None:
            raise SensorCheckFault(FaultKind.STALE, f"no sensor frame yet: {cause}")
        age_s = now_s - self._fresh_at_s
        if age_s > self.timeout_s + 1e-9:
            raise SensorCheckFault(
                FaultKind.STALE,
                f"sensor frames stale for {age_s:.3f} s (no frame: {cause}; limit {self.timeout_s} s)",
            )

    def check(self, frame: SensorFrame, now_s: float, tau3_nm: float) -> None:
        """Raise if ``frame`` (read at clock time ``now_s``, with derived τ3) cannot be trusted."""
        fresh = (self._last_seq is None or frame.seq > self._last_seq) and frame.t_s > self._last_t_s
        if fresh:
            self._last_seq = frame.seq
            self._last_t_s = frame.t_s
            self._fresh_at_s = now_s
        elif self._fresh_at_s is not None and now_s - self._fresh_at_s > self.timeout_s + 1e-9:
            raise SensorCheckFault(
                FaultKind.STALE,
                f"sensor frames stale for {now_s - self._fresh_at_s:.3f} s "
                f"(seq {frame.seq}, t {frame.t_s:.3f} s; limit {self.timeout_s} s)",
            )
        p1, p2 = frame.psi1_deg, frame.psi2_deg
        self._check_values(p1, p2, frame.odometry_m)
        if fresh and self.stuck_s is not None:
            self._check_stuck(p1, p2, frame.t_s)
        if abs(tau3_nm) > self.max_torque_nm:
            raise SensorCheckFault(
                FaultKind.OVER_TORQUE,
                f"joint torque {tau3_nm:.2f} Nm over the limit {self.max_torque_nm} Nm",
            )
        if frame.faults:  # any bit set (FaultFlag.NONE is 0; truth is 10× cheaper than != on an IntFlag)
            raise SensorCheckFault(FaultKind.ROBOT, f"robot reports faults: {describe_faults(frame.faults)}")

    def _check_values(self, p1: float, p2: float, odo: float) -> None:
        """Finite values, the pots within their mechanical range."""
        if not (isfinite(p1) and isfinite(p2) and isfinite(odo)):
            raise SensorCheckFault(
                FaultKind.NAN, f"non-finite sensor value: psi1={p1} psi2={p2} odometry={odo}"
            )
        if not (self._lo1 <= p1 <= self._hi1 and self._lo2 <= p2 <= self._hi2):
            lo1, hi1 = self.psi1_range
            lo2, hi2 = self.psi2_range
            raise SensorCheckFault(
                FaultKind.RANGE,
                f"potentiometer out of range: psi1={p1:.2f} deg (range {lo1:.1f}..{hi1:.1f}), "
                f"psi2={p2:.2f} deg (range {lo2:.1f}..{hi2:.1f})",
            )

    def _check_stuck(self, p1: float, p2: float, t_s: float) -> None:
        """A fresh frame: unrolled for the two pots, ψ1 first (the tick's cost)."""
        assert self.stuck_s is not None  # the caller checks (noisy sensors only)
        if p1 != self._same1:
            self._same1, self._since1 = p1, t_s
        elif t_s - self._since1 >= self.stuck_s - 1e-9:
            self._stuck(1, p1, t_s - self._since1)
        if p2 != self._same2:
            self._same2, self._since2 = p2, t_s
        elif t_s - self._since2 >= self.stuck_s - 1e-9:
            self._stuck(2, p2, t_s - self._since2)

    def _stuck(self, pot: int, value: float, for_s: float) -> None:
        """A pot has given the same reading in every fresh frame for ``stuck_s``: the fault."""
        raise SensorCheckFault(
            FaultKind.STUCK,
            f"psi{pot} has read exactly {value:.2f} deg in every frame for {for_s:.2f} s "
            f"while the frames keep coming: a stuck potentiometer (limit safety.stuck_sensor_s "
            f"{self.stuck_s} s; set it to null for sensors that can hold a value)",
        )


def classify_fault(exc: Exception) -> tuple[str, str]:
    """The fault kind and reason of an exception that ends a run (the runner's fault boundary)."""
    if isinstance(exc, SensorCheckFault):
        return exc.kind, str(exc)
    if isinstance(exc, BackendError):
        return FaultKind.BACKEND, str(exc)
    if isinstance(exc, StaleSensorError):  # a backend's own timeout (CAN)
        return FaultKind.STALE, str(exc)
    if isinstance(exc, SensorFault):  # raised by a backend itself
        return FaultKind.SENSOR, str(exc)
    if isinstance(exc, OSError):  # the recorder cannot write: stop the robot, keep what was recorded
        where = f"{exc.filename}: " if exc.filename else ""
        return FaultKind.RECORDING, f"cannot record: {where}{exc.strerror or exc}"
    return FaultKind.EXCEPTION, f"{type(exc).__name__}: {exc}"
