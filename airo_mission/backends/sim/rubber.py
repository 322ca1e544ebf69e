"""Omni-wheel rubber (Fig. 10) and the joint angle change it causes (eq. 12).

The rubber stiffens: F = a·d^p through the measured point (2 mm, 50 N) with
p ≈ 2.1 (PHYSICS.md). A linear law through the same point would give 0.53 mm
of restoration for the paper's 35.5 → 22.2 N drop; the power law gives the
paper's 0.34 mm, and it also makes a wheel that gravity already presses
harder restore less for the same force drop.

Eq. (12) is used with the two acos changes *adding* (link 2's angle taken as
π − acos(Hs2/L2), PHYSICS.md): that reproduces the paper's 0.59°. The
printed difference (0.197°) is available as ``reading="printed"``.
"""

from __future__ import annotations

import math
from typing import Literal

from airo_mission.robot.geometry import shaft_space_m
from airo_mission.robot.params import RobotParams

__all__ = [
    "rubber_coefficient",
    "rubber_deflection_m",
    "rubber_force_n",
    "restoration_m",
    "joint_angle_change_deg",
    "Eq12Reading",
]

Eq12Reading = Literal["adding", "printed"]


def rubber_coefficient(robot: RobotParams) -> float:
    """a of F = a·d^p [N/m^p], fixed by the measured reference point."""
    return robot.rubber_ref_force_n / robot.rubber_ref_deflection_m**robot.rubber_exponent


def rubber_deflection_m(force_n: float, robot: RobotParams) -> float:
    """Rubber compression d = (F/a)^(1/p) under normal force F (0 for F ≤ 0: no contact)."""
    if force_n <= 0.0:
        return 0.0
    return (force_n / rubber_coefficient(robot)) ** (1.0 / robot.rubber_exponent)


def rubber_force_n(deflection_m: float, robot: RobotParams) -> float:
    """F = a·d^p (inverse of :func:`rubber_deflection_m`)."""
    if deflection_m <= 0.0:
        return 0.0
    return rubber_coefficient(robot) * deflection_m**robot.rubber_exponent


def restoration_m(force_before_n: float, force_after_n: float, robot: RobotParams, preload_n: float = 0.0) -> float:
    """How far the rubber springs back when its load drops, on top of a preload [m].

    The preload (gravity pressing the wheel on its wall) moves the operating
    point up the stiffening curve, so the same drop restores less. The
    loading curve's spring-back is scaled by ``rubber_unloading_share``
    (1 in the derived profile: Fig. 10 measured loading only; a hysteretic
    rubber gives back less on unloading).
    """
    return robot.rubber_unloading_share * (
        rubber_deflection_m(force_before_n + preload_n, robot) - rubber_deflection_m(force_after_n + preload_n, robot)
    )


def joint_angle_change_deg(
    restoration_p2_m: float,
    restoration_p3_m: float,
    robot: RobotParams,
    reading: Eq12Reading = "adding",
) -> float:
    """Δθ3 of eq. (12) from the rubber restoration at the wheels p2 and p3 [deg].

    Link 3 carries wheels at both ends, so its shaft space shrinks by both
    restorations (the paper's 2 × 0.34 mm); link 2 only by the one at p2.
    """
    hs = shaft_space_m(robot)
    l2, l3 = robot.link2_length_m, robot.link3_length_m
    dh3 = restoration_p2_m + restoration_p3_m
    dh2 = restoration_p2_m
    change3 = math.acos(max(-1.0, min(1.0, (hs - dh3) / l3))) - math.acos(hs / l3)
    change2 = math.acos(max(-1.0, min(1.0, (hs - dh2) / l2))) - math.acos(hs / l2)
    total = change3 + change2 if reading == "adding" else change3 - change2
    return math.degrees(total)
