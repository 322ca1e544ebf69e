"""Can the middle joint's trajectory take the front body through a tee's turn? (issue 28, item 5)

Planar kinematics of the bending plane (Fig. 5/6), u along the entry leg's
travel, w across the pipe towards the exit leg (w = −x of Fig. 6), the
exit leg's mouth on the wall w = Dp/2. Directions are angles from +u towards
+w: a = φ − 90° of Fig. 6, so the straight posture's link 2 points at
a2 = φ2 − 90° = +9.2° and link 3 at a3 = φ3 − 90° = −9.2° (θ3 = a3 − a2 =
−18.4°); the middle joint M sits at w = +Hs/2, the head joint J (the front
omni-wheel pair, radius Rw) at w = −Hs/2.

While the joint bends along eq. (17), link 2's wheels stay on the entry
leg's walls (link 2 keeps its straight-pipe direction a2 and M its place
across the pipe), so link 3 points at a3 = a2 + θ3 and the front pair is at
w_J = Hs/2 + L3·sin(a2 + θ3). The front pair enters the exit leg when its rim
clears the main pipe's wall line, w_J − Rw ≥ Dp/2; the smallest bend that
does it is

    θ3,req = asin((Dp/2 + Rw − Hs/2)/L3) − a2 = 38.5° (AIRo-5.2, 4 in tee),

against the paper's θ3,max = α + β = 50° (section IV-C: "reaches only up to
50 deg", the value that passed every course) and the 62.17° of the earlier
work at zero normal force. A trajectory whose largest bend α + β falls short
never brings the front pair into the exit leg, whatever the timing: the
simulator fails such a traverse (cause ``infeasible``, :mod:`..backends.sim.plant`)
and ``validate`` (so ``tune``, which loads each candidate as a mission)
refuses the setting with this reason.

Assumptions (docs/simulator.md, "Trajectory feasibility"): link 2 held at its
straight-pipe angle (its wheels pressed by τ3d), the wheels' rims as circles
of radius Rw in the bending plane, a sharp-cornered equal tee.
"""

from __future__ import annotations

import math

from airo_mission.robot.geometry import DEFAULT_PIPE_DIAMETER_M, shaft_space_m
from airo_mission.robot.params import RobotParams

__all__ = ["link2_direction_deg", "front_pair_clearance_m", "required_bend_deg", "trajectory_problem"]


def link2_direction_deg(robot: RobotParams) -> float:
    """a2: link 2's direction from the pipe axis towards the exit side in the straight posture (asin(Hs/L2))."""
    return math.degrees(math.asin(min(1.0, shaft_space_m(robot) / robot.link2_length_m)))


def front_pair_clearance_m(
    theta3_deg: float, robot: RobotParams, pipe_diameter_m: float = DEFAULT_PIPE_DIAMETER_M
) -> float:
    """w_J − Rw − Dp/2 at middle-joint angle ``theta3_deg``: ≥ 0 when the front pair's rim is in the exit leg."""
    hs = shaft_space_m(robot)
    a3 = math.radians(link2_direction_deg(robot) + theta3_deg)
    w_j = hs / 2.0 + robot.link3_length_m * math.sin(a3)
    return w_j - robot.wheel_radius_m - pipe_diameter_m / 2.0


def required_bend_deg(robot: RobotParams, pipe_diameter_m: float = DEFAULT_PIPE_DIAMETER_M) -> float:
    """θ3,req: the smallest middle-joint angle that brings the front pair into the exit leg (inf if none)."""
    reach = (pipe_diameter_m / 2.0 + robot.wheel_radius_m - shaft_space_m(robot) / 2.0) / robot.link3_length_m
    if reach >= 1.0:
        return math.inf
    return math.degrees(math.asin(reach)) - link2_direction_deg(robot)


def trajectory_problem(
    alpha_deg: float, beta_deg: float, robot: RobotParams, pipe_diameter_m: float = DEFAULT_PIPE_DIAMETER_M
) -> str | None:
    """Why eq. (17) with ``alpha_deg``, ``beta_deg`` cannot take the head through a turn (None if it can)."""
    need = required_bend_deg(robot, pipe_diameter_m)
    peak = alpha_deg + beta_deg
    if peak + 1e-9 >= need:
        return None
    if not math.isfinite(need):
        return (f"no bend of the middle joint brings the front wheel pair into the exit leg of a "
                f"{pipe_diameter_m * 1000:.0f} mm pipe (link 3 is too short)")
    return (f"the trajectory's largest bend alpha_deg + beta_deg = {peak:g}° is below the {need:.1f}° "
            f"the front wheel pair needs to enter the exit leg of a {pipe_diameter_m * 1000:.0f} mm tee "
            f"(robot/turn_path.py; the paper uses 50°): raise alpha_deg or beta_deg")
