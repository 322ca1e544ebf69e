"""The robot's joint firmware: what runs on the joint controller, at 1 kHz.

Modes follow :class:`~airo_mission.backends.base.Mode`:

* TORQUE — PI loop on potentiometer 1 towards ψ1d = R1·(ψ2/R2 + τ3d/Ke)
  (eqs 15-16);
* ANGLE — PID loop on potentiometer 2 towards ψ2d = R2·θ3d (eqs 13-14);
* BRAKE — the motor holds its position, the wheels are braked;
* IDLE — motor and wheels off (the geared motor is not back-drivable, so
  the joint holds like BRAKE; the wheels stop).

The motor is velocity-driven: the controller's output is the motor-side
angular rate, limited by the DC motor's torque-speed line
(:func:`.bend_load.motor_rate_limit_rad_s`): Table I's joint speed
(1.43 rad/s) with no load, falling linearly to zero at the peak torque
(15 Nm) while the motor drives against the SEA's torque (moving with the
torque it delivers); the SEA twist is limited to the peak torque (the motor
stalls there). A watchdog
brakes when no command came for 0.2 s. The loops act on noise-free readings
(the firmware filters its own ADC); the host sees the noisy ones.

The same class runs inside the CAN robot emulator: it knows nothing about
pipes; the plant gives it the joint-side angle θ3 each step.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from airo_mission.backends.base import Command, FaultFlag, Mode
from airo_mission.control.pid import PIController, PIDController, psi1_error_deg, psi2_target_deg
from airo_mission.robot.params import RobotParams
from airo_mission.robot.sensing import psi2_for

__all__ = ["FirmwareGains", "JointFirmware", "firmware_gains", "WATCHDOG_S", "FIRMWARE_RATE_HZ"]

WATCHDOG_S = 0.2
#: the modes in which the wheels and the joint loops run (a module tuple: read every tick and firmware step)
_DRIVING = (Mode.TORQUE, Mode.ANGLE)
_NO_FAULTS = FaultFlag.NONE
FIRMWARE_RATE_HZ = 1000.0


@dataclass(frozen=True)
class FirmwareGains:
    """Loop gains in SI-like units: e in potentiometer degrees, output in potentiometer deg/s."""

    torque_kp: float = 40.0
    torque_ki: float = 400.0
    angle_kp: float = 10.0
    angle_ki: float = 25.0
    angle_kd: float = 0.0


def firmware_gains(robot: RobotParams) -> FirmwareGains:
    """The robot's loop gains (declared unknowns of its profile: the paper gives eqs 14 and 16, not the gains)."""
    return FirmwareGains(
        torque_kp=robot.firmware_torque_kp,
        torque_ki=robot.firmware_torque_ki,
        angle_kp=robot.firmware_angle_kp,
        angle_ki=robot.firmware_angle_ki,
    )


def _motor_rate(rate: float, frac: float, rmax: float) -> float:
    """The motor's torque-speed line: driving with the SEA torque it delivers (``frac`` = τ3/τpeak), it slows.

    Moving in the direction the SEA torque resists (rate and twist of the
    same sign), the limit falls linearly from ``rmax`` to 0 at the peak torque.
    """
    if rate > 0.0:
        lim = rmax if frac <= 0.0 else rmax * (1.0 - frac) if frac < 1.0 else 0.0
        return lim if rate > lim else rate
    lim = rmax if frac >= 0.0 else rmax * (1.0 + frac) if frac > -1.0 else 0.0
    return -lim if rate < -lim else rate


class JointFirmware:
    """Joint controller state and one-step update; the plant supplies θ3."""

    def __init__(self, robot: RobotParams, theta3in_deg: float, gains: FirmwareGains | None = None) -> None:
        self.robot = robot
        self.gains = gains or firmware_gains(robot)
        self.theta3in_deg = theta3in_deg
        self.mode = Mode.IDLE
        self.command = Command(Mode.IDLE)
        self.last_command_t_s = 0.0
        self.watchdog_tripped = False
        r = robot
        self._r1, self._r2, self._ke = r.pot1_gear_ratio, r.pot2_gear_ratio, r.sea_stiffness_nm_per_deg
        self._rate_max_deg_s = math.degrees(r.joint_speed_rad_s)
        self._twist_max_deg = r.peak_torque_nm / r.sea_stiffness_nm_per_deg
        g = self.gains
        # anti-windup: the integral alone may ask for at most the motor's rate limit
        rmax = self._rate_max_deg_s
        self.torque_pi = PIController(  # eq. (16)
            g.torque_kp, g.torque_ki, rmax * self._r1 / g.torque_ki if g.torque_ki > 0 else math.inf
        )
        self.angle_pid = PIDController(  # eq. (14)
            g.angle_kp, g.angle_ki, g.angle_kd, rmax * self._r2 / g.angle_ki if g.angle_ki > 0 else math.inf
        )

    # ------------------------------------------------------------ commands

    def receive(self, command: Command, t_s: float) -> None:
        """A command from the host; feeds the watchdog."""
        self.command = command
        self.last_command_t_s = t_s
        self.watchdog_tripped = False
        self._set_mode(command.mode)

    def check_watchdog(self, t_s: float) -> None:
        """Brake when the host has been silent for :data:`WATCHDOG_S`."""
        if not self.watchdog_tripped and t_s - self.last_command_t_s >= WATCHDOG_S - 1e-9:
            self.watchdog_tripped = True
            self._set_mode(Mode.BRAKE)

    def brake(self) -> None:
        self.command = Command(Mode.BRAKE)
        self._set_mode(Mode.BRAKE)

    def _set_mode(self, mode: Mode) -> None:
        if mode != self.mode:
            self.torque_pi.reset()
            self.angle_pid.reset()
        self.mode = mode

    @property
    def wheel_speed_cmd_mps(self) -> float:
        """Drive speed the wheels are asked for (0 unless TORQUE or ANGLE)."""
        if self.mode in _DRIVING:
            v = self.command.wheel_speed_mps
            vmax = self.robot.max_speed_mps
            return max(-vmax, min(vmax, v))
        return 0.0

    @property
    def roll_rate_cmd_deg_s(self) -> float:
        return self.command.roll_rate_deg_s if self.mode in _DRIVING else 0.0

    def faults(self, theta3_deg: float) -> FaultFlag:
        flags = _NO_FAULTS
        if self.watchdog_tripped:
            flags |= FaultFlag.WATCHDOG
        if abs(self.tau3_nm(theta3_deg)) > self.robot.max_continuous_torque_nm:
            flags |= FaultFlag.OVER_TORQUE
        return flags

    def tau3_nm(self, theta3_deg: float) -> float:
        """τ3 = Ke·(θ3in − θ3) (eqs 3-4)."""
        return self._ke * (self.theta3in_deg - theta3_deg)

    # ------------------------------------------------------------ loops

    def error(self, theta3_deg: float) -> float:
        """Loop error in potentiometer degrees for the current mode (0 when braked)."""
        if self.mode == Mode.TORQUE:
            return psi1_error_deg(theta3_deg, self.theta3in_deg, self.command.torque_nm / self._ke, self._r1)
        if self.mode == Mode.ANGLE:
            return psi2_target_deg(self.command.angle_deg, self._r2) - psi2_for(theta3_deg, self.robot)
        return 0.0

    def is_quiescent(self, theta3_deg: float, tol: float = 1e-7) -> bool:
        """True when one more step would change nothing (braked, or settled on target)."""
        if self.mode not in _DRIVING:
            return True
        integral = self.torque_pi.integral if self.mode == Mode.TORQUE else self.angle_pid.integral
        return abs(self.error(theta3_deg)) < tol and abs(integral) < tol

    def run(self, n_steps: int, dt_s: float, joint_angle: Callable[[float, int], float]) -> float:
        """Advance ``n_steps`` firmware steps; ``joint_angle(θ3in, k)`` gives θ3 at step k. Returns θ3."""
        mode = self.mode
        th_in = self.theta3in_deg
        theta3 = joint_angle(th_in, 0)
        if mode not in _DRIVING:
            for k in range(1, n_steps + 1):
                theta3 = joint_angle(th_in, k)
            return theta3
        r1, r2 = self._r1, self._r2
        rmax, twist = self._rate_max_deg_s, self._twist_max_deg
        inv_twist = 1.0 / twist  # SEA twist / twist at the peak torque = |τ3| / τ_peak
        offset = self.command.torque_nm / self._ke
        psi2d = psi2_target_deg(self.command.angle_deg, r2)  # eq. (13)
        # control/pid.py's update arithmetic, unrolled (see its docstring); gains, limits and state are theirs
        pi, pid = self.torque_pi, self.angle_pid
        # the mode once, not per firmware step: an Enum member read off its class costs ~0.1 µs, ×50 a tick
        torque = mode == Mode.TORQUE
        if torque:
            kp, ki, kd, ilim, integ, last = pi.kp, pi.ki, 0.0, pi.integral_limit, pi.integral, None
        else:
            kp, ki, kd, ilim, integ, last = pid.kp, pid.ki, pid.kd, pid.integral_limit, pid.integral, pid.last_measurement
        for k in range(1, n_steps + 1):
            if torque:
                e = r1 * (theta3 + offset - th_in)  # eq. (15): psi1_error_deg
                integ = max(-ilim, min(ilim, integ + e * dt_s))
                rate = (kp * e + ki * integ) / r1  # eq. (16): PIController.update
            else:
                psi2 = r2 * theta3  # eq. (2)
                e = psi2d - psi2  # eq. (13)
                d = 0.0 if last is None else (psi2 - last) / dt_s
                last = psi2
                integ = max(-ilim, min(ilim, integ + e * dt_s))
                rate = (kp * e + ki * integ - kd * d) / r2  # eq. (14): PIDController.update
            th_in += _motor_rate(rate, (th_in - theta3) * inv_twist, rmax) * dt_s
            if th_in - theta3 > twist:  # motor stalls at the peak torque
                th_in = theta3 + twist
            elif theta3 - th_in > twist:
                th_in = theta3 - twist
            theta3 = joint_angle(th_in, k)
        self.theta3in_deg = th_in
        if torque:
            pi.integral = integ
        else:
            pid.integral, pid.last_measurement = integ, last
        return theta3
