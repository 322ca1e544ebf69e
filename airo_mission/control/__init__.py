"""Setpoint laws: cosine trajectory (eq 17), torque target (eq 15), PI/PID (eqs 14, 16), RC filter."""

from airo_mission.control.filters import RCFilter
from airo_mission.control.pid import PIController, PIDController, psi1_target_deg, psi2_target_deg
from airo_mission.control.trajectory import cosine_angle_deg, trajectory_duration_s

__all__ = [
    "RCFilter",
    "PIController",
    "PIDController",
    "psi1_target_deg",
    "psi2_target_deg",
    "cosine_angle_deg",
    "trajectory_duration_s",
]
