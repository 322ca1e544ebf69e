"""The bend's dynamic load: the middle-joint torque needed to follow the cosine trajectory, against the motor.

Why: a faster bend is only better if the motor can follow it. In angle
control the joint drives links 3 and 4 (the front body) along eq. (17),
θ3(t) = −α·cos(ωt) + β. The torque it needs (docs/simulator.md, "Bend
dynamic load"):

* inertia: I34·θ̈3, with I34 the inertia of links 3 and 4 about the middle
  joint: link 3 as a rod of length L3 with its centre of mass at Lg3
  (M3·(Lg3² + L3²/12)), link 4 as I4 about the head joint moved to the
  middle joint by its centre of mass at distance
  r4² = L3² + Lg4² + 2·L3·Lg4·cos θ4 (parallel axes);
  θ̈3 = α·ω²·cos(ωt), at most α·ω²;
* gravity: the moment of links 3–4 about the middle joint in the bending
  plane, (M3·Lg3 + M4·L3)·g·s·sin(φ3 + γ) (eq. 10's term), taken in the
  direction of the turn;
* wheel pressing: the share of τ3d the joint still carries while the wheels
  stay pressed (:data:`TRAVERSE_LOAD_FRACTION`).

The motor is a DC motor behind a gearbox: its torque falls linearly with
speed from the stall torque (Table I's peak joint torque, 15 Nm) to zero at
the no-load speed (Table I's joint speed, 1.43 rad/s). So the joint can
turn at most ω_max(τ) = ω_nl·(1 − |τ|/τ_peak) while it delivers τ
(:func:`motor_rate_limit_rad_s`, used by the firmware model), and it
overheats above the continuous torque (3.76 Nm). The trajectory needs the
rate α·ω·|sin ωt|; where that exceeds ω_max of the torque it needs at that
moment, the joint falls behind: a bend the motor cannot follow lags its
trajectory, the front body does not turn into the exit leg in time and the
engine sees a tracking error (or, pushed against a wall, an over-torque).

How far behind is too far (:func:`clearance_lag_deg`): the head sphere
passes the opening with (Dp − 2·Rr)/2 = 19.5 mm of clearance on each side;
the head's centre is |r_MC| ≈ 0.22 m from the middle joint (edge_release's
lever arms), so a joint more than (Dp − 2Rr)/(2·|r_MC|) ≈ 5° behind the
trajectory while it bends towards the exit puts the head on the wall of the
opening instead of into the exit leg: the plant jams the traverse
(reason ``tracking``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from airo_mission.backends.sim.contact_loss import GRAVITY_MPS2
from airo_mission.backends.sim.course_geometry import TeeConditions
from airo_mission.backends.sim.edge_release import EdgeGeometry
from airo_mission.robot.geometry import DEFAULT_PIPE_DIAMETER_M, straight_posture
from airo_mission.robot.params import RobotParams

__all__ = [
    "TRAVERSE_LOAD_FRACTION",
    "front_inertia_kg_m2",
    "gravity_moment_nm",
    "static_bend_load_nm",
    "motor_rate_limit_rad_s",
    "BendDemand",
    "bend_demand",
    "clearance_lag_deg",
]

TRAVERSE_LOAD_FRACTION = 0.5
"""Share of τ3d the joint still carries while it bends through a tee (wheels kept pressed)."""


def front_inertia_kg_m2(robot: RobotParams, theta4_deg: float | None = None) -> float:
    """I34: links 3 and 4 about the middle joint [kg·m²] (θ4 of the straight posture unless given)."""
    r = robot
    th4 = math.radians(straight_posture(r).theta4_deg if theta4_deg is None else theta4_deg)
    i3 = r.link3_mass_kg * (r.link3_cog_m**2 + r.link3_length_m**2 / 12.0)
    r4_sq = r.link3_length_m**2 + r.link4_cog_m**2 + 2.0 * r.link3_length_m * r.link4_cog_m * math.cos(th4)
    i4_cog = max(r.link4_inertia_kg_m2 - r.link4_mass_kg * r.link4_cog_m**2, 0.0)
    return i3 + i4_cog + r.link4_mass_kg * r4_sq


def gravity_moment_nm(cond: TeeConditions | None, robot: RobotParams) -> float:
    """Gravity's moment on links 3–4 about the middle joint, positive when it resists the turn [Nm]."""
    if cond is None:
        return 0.0
    r = robot
    phi3 = straight_posture(r).phi3_deg
    moment = (r.link3_mass_kg * r.link3_cog_m + r.link4_mass_kg * r.link3_length_m) * GRAVITY_MPS2
    # the head bends towards the exit leg: away from the head's wall when it hangs in the opposite leg
    gamma = 180.0 - cond.gamma_deg if cond.head_into_opposite_leg else cond.gamma_deg
    return moment * cond.gravity_scale * math.sin(math.radians(phi3 + gamma))


def static_bend_load_nm(cond: TeeConditions | None, robot: RobotParams, torque_nm: float) -> float:
    """Torque the joint carries while it bends through a tee, without the inertial part [Nm] (signed like τ3d)."""
    return TRAVERSE_LOAD_FRACTION * torque_nm + gravity_moment_nm(cond, robot)


def clearance_lag_deg(robot: RobotParams, pipe_diameter_m: float = DEFAULT_PIPE_DIAMETER_M) -> float:
    """The largest lag behind the trajectory with which the head still clears the opening [deg]."""
    geo = EdgeGeometry(robot, pipe_diameter_m)
    reach = math.hypot(geo.a_m + geo.mj_w_m, geo.b_m + geo.mj_u_m)
    clearance = max(pipe_diameter_m - 2.0 * robot.sphere_wheel_radius_m, 0.0) / 2.0
    return math.degrees(clearance / reach)


def motor_rate_limit_rad_s(robot: RobotParams, torque_nm: float) -> float:
    """ω_max(τ) = ω_nl·(1 − |τ|/τ_peak): the fastest the joint turns while delivering ``torque_nm``."""
    return robot.joint_speed_rad_s * max(0.0, 1.0 - abs(torque_nm) / robot.peak_torque_nm)


@dataclass(frozen=True, slots=True)
class BendDemand:
    """What following eq. (17) at (α, ω) asks of the joint, over one bend."""

    peak_torque_nm: float
    """max |I34·θ̈3 + static load| over the bend."""
    inertial_peak_nm: float
    """max |I34·θ̈3| = I34·α·ω²."""
    peak_rate_rad_s: float
    """α·ω: the trajectory's fastest joint rate."""
    rate_shortfall_rad_s: float
    """max over the bend of (needed rate − ω_max at the torque needed then), ≤ 0 when the motor can follow."""

    @property
    def followable(self) -> bool:
        return self.rate_shortfall_rad_s <= 0.0


def bend_demand(
    cond: TeeConditions | None,
    robot: RobotParams,
    alpha_deg: float,
    omega_rad_s: float,
    torque_nm: float = -1.0,
    samples: int = 721,
) -> BendDemand:
    """The joint's torque and rate along θ3(t) = −α·cos ωt + β over half a period (the bend)."""
    alpha = math.radians(alpha_deg)
    phase = np.linspace(0.0, math.pi, samples)  # ωt over the bend
    inertia = front_inertia_kg_m2(robot)
    accel = alpha * omega_rad_s**2 * np.cos(phase)
    rate = alpha * omega_rad_s * np.sin(phase)
    load = abs(static_bend_load_nm(cond, robot, torque_nm))
    torque = np.abs(inertia * accel) + load  # worst case: inertia adds to the static load
    limit = robot.joint_speed_rad_s * np.maximum(0.0, 1.0 - torque / robot.peak_torque_nm)
    return BendDemand(
        peak_torque_nm=float(torque.max()),
        inertial_peak_nm=inertia * alpha * omega_rad_s**2,
        peak_rate_rad_s=alpha * omega_rad_s,
        rate_shortfall_rad_s=float((rate - limit).max()),
    )
