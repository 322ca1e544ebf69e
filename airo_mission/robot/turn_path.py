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

__all__ = [
    "link2_direction_deg", "front_pair_clearance_m", "required_bend_deg", "trajectory_problem",
    "FrontPairPath",
]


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


class FrontPairPath:
    """Where the front pair is along the travel while the joint bends: the swept path of the ``swept`` turn model.

    Why (issue 28 item 1, docs/simulator.md "The swept turn model"): a turn
    is late when the front pair — the head joint J, whose wheels must follow
    the head into the exit leg — reaches the mouth's far edge before the bend
    has lifted it into the exit leg. With link 2 held (as above) and the
    middle joint M advancing with the robot along the entry leg, J is at

        u_J = y − b0 − L3·cos a3,0 + L3·cos(a2 + θ3)

    past the near edge, y the head's travel past the edge (the straight
    posture's sphere centre, which the plant advances) and b0 the straight
    posture's J → sphere centre along the travel. The front pair's rim is in
    the mouth while u_J + Rw ≤ Dp; the bend takes it into the exit leg at
    θ3 ≥ θ3,req (:func:`required_bend_deg`). The head sphere does not bound
    it first: after it rolls off the edge (backends/sim/edge_release.py) it
    is in the exit leg, and it can stay there, at L4 from J, until J is
    (Dp − Rr) + sqrt(L4² − (Dp/2 + Hs/2)²) ≈ 181 mm past the edge, far beyond
    the front pair's Dp − Rw = 74 mm.
    """

    def __init__(self, robot: RobotParams, pipe_diameter_m: float = DEFAULT_PIPE_DIAMETER_M) -> None:
        hs = shaft_space_m(robot)
        self.a2_deg = link2_direction_deg(robot)
        self.link3_m = robot.link3_length_m
        straight_a3 = math.radians(-self.a2_deg)  # θ3 = −2·asin(Hs/L): a3 = a2 + θ3 = −a2
        reach = pipe_diameter_m / 2.0 - robot.sphere_wheel_radius_m + hs / 2.0
        b0 = math.sqrt(max(robot.link4_length_m**2 - reach * reach, 0.0))
        self.offset_m = -b0 - self.link3_m * math.cos(straight_a3)
        self.far_edge_m = pipe_diameter_m - robot.wheel_radius_m
        """The largest u_J at which the front pair's rim is still inside the mouth (Dp − Rw)."""
        self.required_bend_deg = required_bend_deg(robot, pipe_diameter_m)

    def front_pair_u_m(self, head_past_edge_m: float, theta3_deg: float) -> float:
        """u_J: the head joint's position past the near edge at head travel ``head_past_edge_m`` and bend ``theta3_deg``."""
        return head_past_edge_m + self.offset_m + self.link3_m * math.cos(math.radians(self.a2_deg + theta3_deg))

    def straight_limit_m(self) -> float:
        """Head travel past the edge at which a straight front pair reaches the far edge (no bend can save it then)."""
        return self.far_edge_m - self.offset_m - self.link3_m * math.cos(math.radians(-self.a2_deg))

    def passed_mouth(self, head_past_edge_m: float, theta3_deg: float) -> bool:
        """The front pair's rim is past the mouth's far edge while it is not yet in the exit leg (a late turn)."""
        if theta3_deg >= self.required_bend_deg:
            return False
        return self.front_pair_u_m(head_past_edge_m, theta3_deg) > self.far_edge_m

