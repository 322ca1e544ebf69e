"""The cosine trajectory of the middle joint during T-branch travel (eq. 17)."""

from __future__ import annotations

import math

__all__ = ["cosine_angle_deg", "trajectory_duration_s"]


def cosine_angle_deg(t_s: float, alpha_deg: float, beta_deg: float, omega_rad_s: float) -> float:
    """θ3d(t) = −α·cos(ωt) + β (eq. 17), t measured from the switch to angle control."""
    return -alpha_deg * math.cos(omega_rad_s * t_s) + beta_deg


def trajectory_duration_s(omega_rad_s: float, periods: float = 1.0) -> float:
    """How long ``periods`` of the cosine last: a full period bends and straightens again."""
    return periods * 2.0 * math.pi / omega_rad_s
