"""Straight-pipe posture of the four-link robot from its geometry (Fig. 5, PHYSICS.md).

In a straight pipe the links zigzag between the walls: the omni-wheel shafts
can move within Hshaft = W − 2·Rw across the pipe (the paper's value, 0.016 m
for AIRo-5.2), so link i spans Hshaft across the pipe over its length Li. The
head sphere rests on the wall at Dp/2 − Rr from the axis. Everything the
simulator and the other backends need about the resting posture comes from
here, so that ψ1/ψ2 in a straight pipe are a consequence of geometry, not
constants.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from airo_mission.errors import ConfigError
from airo_mission.robot.params import RobotParams

__all__ = ["StraightPosture", "straight_posture", "wheel_space_m", "shaft_space_m", "DEFAULT_PIPE_DIAMETER_M"]

DEFAULT_PIPE_DIAMETER_M = 0.104
"""The 4 in gas main of the paper's experiments (Table II: Dp)."""


def wheel_space_m(robot: RobotParams, pipe_diameter_m: float) -> float:
    """Hw = 2·sqrt((Dp/2)² − (W/2)²): the chord the wheel pair can move within."""
    half = pipe_diameter_m / 2.0
    inside = half * half - (robot.wheel_pair_width_m / 2.0) ** 2
    if inside <= 0:
        raise ConfigError(
            f"wheel pair width {robot.wheel_pair_width_m} m does not fit a {pipe_diameter_m} m pipe"
        )
    return 2.0 * math.sqrt(inside)


def shaft_space_m(robot: RobotParams) -> float:
    """Hshaft = W − 2·Rw (the paper's formula; PHYSICS.md: not Hw − 2·Rw)."""
    return robot.wheel_pair_width_m - 2.0 * robot.wheel_radius_m


@dataclass(frozen=True, slots=True)
class StraightPosture:
    """Resting posture in a straight pipe; angles in degrees, absolute ones from +x (Fig. 6)."""

    pipe_diameter_m: float
    hw_m: float
    hshaft_m: float
    phi2_deg: float
    phi3_deg: float
    phi4_deg: float
    theta3_deg: float
    theta4_deg: float
    theta3in_deg: float
    psi1_deg: float
    psi2_deg: float


def straight_posture(
    robot: RobotParams, torque_nm: float = -1.0, pipe_diameter_m: float = DEFAULT_PIPE_DIAMETER_M
) -> StraightPosture:
    """The zigzag posture in a straight pipe under middle-joint torque ``torque_nm``.

    φ3 = acos(Hs/L3), φ2 = 180° − acos(Hs/L2), θ3 = φ3 − φ2 (= −18.41° for
    AIRo-5.2). The head joint sits at +Hs/2 from the axis and the head sphere
    centre at −(Dp/2 − Rr), which fixes φ4 and θ4 = φ4 − φ3. The motor side
    θ3in = θ3 + τ3/Ke (eqs 3-4) and the potentiometers follow from eqs 1-2.
    """
    hs = shaft_space_m(robot)
    hw = wheel_space_m(robot, pipe_diameter_m)
    if hs <= 0 or hs >= min(robot.link2_length_m, robot.link3_length_m):
        raise ConfigError(f"shaft space {hs:.4f} m is impossible for links of this length")
    phi3 = math.degrees(math.acos(hs / robot.link3_length_m))
    phi2 = 180.0 - math.degrees(math.acos(hs / robot.link2_length_m))
    theta3 = phi3 - phi2
    reach = pipe_diameter_m / 2.0 - robot.sphere_wheel_radius_m + hs / 2.0
    if reach <= 0 or reach >= robot.link4_length_m:
        raise ConfigError(f"head link cannot reach the wall of a {pipe_diameter_m} m pipe")
    phi4 = math.degrees(math.acos(-reach / robot.link4_length_m))
    theta4 = phi4 - phi3
    theta3in = theta3 + torque_nm / robot.sea_stiffness_nm_per_deg
    return StraightPosture(
        pipe_diameter_m=pipe_diameter_m,
        hw_m=hw,
        hshaft_m=hs,
        phi2_deg=phi2,
        phi3_deg=phi3,
        phi4_deg=phi4,
        theta3_deg=theta3,
        theta4_deg=theta4,
        theta3in_deg=theta3in,
        psi1_deg=theta3in * robot.pot1_gear_ratio,
        psi2_deg=theta3 * robot.pot2_gear_ratio,
    )
