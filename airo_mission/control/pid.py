"""The joint controllers of the robot's firmware: torque PI (eqs 15-16) and angle PID (eqs 13-14).

Both act on potentiometer readings, as the firmware does: the torque loop
drives ψ1 to ψ1d = R1·(ψ2/R2 + τ3d/Ke); the angle loop drives ψ2 to ψ2d =
R2·θ3d. The simulator's firmware model
(:mod:`airo_mission.backends.sim.firmware`, also inside the CAN robot
emulator) runs these controllers at 1 kHz: their gains, limits and state,
with :meth:`PIController.update`'s and :meth:`PIDController.update`'s
arithmetic unrolled into its loop (a method call per step would cost a
quarter of the simulator's speed); ``tests/test_control_firmware.py``
checks the unrolled loop against these methods step for step.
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
    #: ∫e dt so far (the state a loop carries from one step to the next)
    integral: float = 0.0

    def reset(self) -> None:
        self.integral = 0.0

    def update(self, error: float, dt_s: float) -> float:
        self.integral = max(-self.integral_limit, min(self.integral_limit, self.integral + error * dt_s))
        return self.kp * error + self.ki * self.integral


@dataclass
class PIDController:
    """v = Kp·e − Kd·dψ/dt + Ki·∫e dt (eq. 14): derivative on the measurement, not the error."""

    kp: float
    ki: float
    kd: float
    integral_limit: float = 1e9
    integral: float = 0.0
    #: the previous measurement (None: the next step has no rate yet)
    last_measurement: float | None = None

    def reset(self) -> None:
        self.integral = 0.0
        self.last_measurement = None

    def update(self, error: float, measurement: float, dt_s: float) -> float:
        rate = 0.0 if self.last_measurement is None else (measurement - self.last_measurement) / dt_s
        self.last_measurement = measurement
        self.integral = max(-self.integral_limit, min(self.integral_limit, self.integral + error * dt_s))
        return self.kp * error + self.ki * self.integral - self.kd * rate
