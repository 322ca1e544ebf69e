"""The joint controllers of the robot's firmware: torque PI (eqs 15-16) and angle PID (eqs 13-14).

Both act on potentiometer readings, as the firmware does: the torque loop
drives ψ1 to ψ1d = R1·(ψ2/R2 + τ3d/Ke); the angle loop drives ψ2 to ψ2d =
R2·θ3d. The simulator's firmware model
(:mod:`airo_mission.backends.sim.firmware`, also inside the CAN robot
emulator) runs these controllers at 1 kHz.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["psi1_target_deg", "psi1_error_deg", "psi2_target_deg", "PIController", "PIDController"]


def psi1_target_deg(psi2_deg: float, torque_nm: float, r1: float, r2: float, ke_nm_per_deg: float) -> float:
    """ψ1d = R1·(ψ2/R2 + τ3d/Ke) (eq. 15)."""
    return r1 * (psi2_deg / r2 + torque_nm / ke_nm_per_deg)


def psi1_error_deg(theta3_deg: float, theta3in_deg: float, twist_target_deg: float, r1: float) -> float:
    """ψ1d − ψ1 = R1·(θ3 + τ3d/Ke − θ3in): eq. (15) with ψ2/R2 = θ3 (eq. 2) and ψ1 = R1·θ3in (eq. 1).

    ``twist_target_deg`` is τ3d/Ke, the spring twist the torque command asks for (eqs 3-4).
    """
    return r1 * (theta3_deg + twist_target_deg - theta3in_deg)


def psi2_target_deg(theta3d_deg: float, r2: float) -> float:
    """ψ2d = R2·θ3d (eq. 13)."""
    return r2 * theta3d_deg


@dataclass
class PIController:
    """v = Kp·e + Ki·∫e dt (eq. 16), with the integral clamped against wind-up."""

    kp: float
    ki: float
    integral_limit: float = 1e9
    _integral: float = 0.0

    def reset(self) -> None:
        self._integral = 0.0

    @property
    def integral(self) -> float:
        return self._integral

    def update(self, error: float, dt_s: float) -> float:
        self._integral = max(-self.integral_limit, min(self.integral_limit, self._integral + error * dt_s))
        return self.kp * error + self.ki * self._integral


@dataclass
class PIDController:
    """v = Kp·e − Kd·dψ/dt + Ki·∫e dt (eq. 14): derivative on the measurement, not the error."""

    kp: float
    ki: float
    kd: float
    integral_limit: float = 1e9
    _integral: float = 0.0
    _last_measurement: float | None = None

    def reset(self) -> None:
        self._integral = 0.0
        self._last_measurement = None

    @property
    def integral(self) -> float:
        return self._integral

    def update(self, error: float, measurement: float, dt_s: float) -> float:
        rate = 0.0 if self._last_measurement is None else (measurement - self._last_measurement) / dt_s
        self._last_measurement = measurement
        self._integral = max(-self.integral_limit, min(self.integral_limit, self._integral + error * dt_s))
        return self.kp * error + self.ki * self._integral - self.kd * rate
