"""The swept turn model (issue 28 item 1): the release and the late turn from the geometry, not two rules of thumb.

Which bugs make these fail: a release that still moves the sphere's centre
with the robot (sin β = y/Rr, the sphere off the edge after Rr = 32.5 mm)
instead of keeping it L4 from the head joint; a lever arm that does not
turn with link 4; a front pair placed without the bend's retreat or the
advance; a late check that fires again when the trajectory comes back down
in the exit leg (every attempt "late"); the window model's 52 mm still
deciding a swept-model traverse; a robot that passes the tee with no
traverse and is still counted as in the branch.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_helpers import FORWARD, angle_trajectory, backend, drive, ticks_to_contact_loss

from airo_mission.backends.sim.course_geometry import tee_conditions
from airo_mission.backends.sim.edge_release import RollingEdge
from airo_mission.mission.pipe import PipeTee
from airo_mission.robot.geometry import shaft_space_m
from airo_mission.robot.params import RobotParams, robot_profile
from airo_mission.robot.turn_path import FrontPairPath, required_bend_deg

DP = 0.104
SWEPT = robot_profile("airo-5.2-swept")


def test_the_sphere_leaves_the_edge_when_link_4_has_turned_round_it() -> None:
    rigid = SWEPT.model_copy(update={"sphere_edge_indentation_m": 0.0})
    roll = RollingEdge(rigid, DP)
    hs, l4, rr = shaft_space_m(rigid), rigid.link4_length_m, rigid.sphere_wheel_radius_m
    across = DP / 2 + hs / 2
    b0 = math.sqrt(l4**2 - (across - rr) ** 2)
    assert roll.release_travel_m == pytest.approx(rr + b0 - math.sqrt(l4**2 - across**2), rel=1e-12)
    assert roll.release_travel_m == pytest.approx(0.0448, abs=2e-4)  # not Rr = 32.5 mm
    # at every β of the roll the centre is Rr from the edge and L4 from the head joint
    for k in (0, 400, 1000, 1600, 2000):
        beta, y = roll.beta_rad[k], roll.travel_m[k]
        centre = np.array([DP / 2 - rr * math.cos(beta), rr * math.sin(beta)])  # (w across, u along)
        joint = np.array([-hs / 2, y - b0])
        assert float(np.linalg.norm(centre - joint)) == pytest.approx(l4, rel=1e-9)
    assert np.all(np.diff(roll.travel_m) > 0) and np.all(np.diff(roll.share) >= -1e-12)
    assert roll.share[0] == 0.0 and roll.share[-1] == pytest.approx(1.0)
    assert float(roll.released_share(-0.01)) == 0.0 and float(roll.released_share(0.05)) == 1.0
    # the silicone pressed in at the edge: a smaller radius there, an earlier release
    assert RollingEdge(SWEPT, DP).release_travel_m < roll.release_travel_m


def test_the_front_pair_path_under_the_bend_and_the_advance() -> None:
    path = FrontPairPath(SWEPT, DP)
    straight = -2 * math.degrees(math.asin(shaft_space_m(SWEPT) / SWEPT.link3_length_m))
    reach = DP / 2 - SWEPT.sphere_wheel_radius_m + shaft_space_m(SWEPT) / 2
    b0 = math.sqrt(SWEPT.link4_length_m**2 - reach**2)
    assert path.front_pair_u_m(0.05, straight) == pytest.approx(0.05 - b0, abs=1e-9)
    # bending pulls the front pair back towards the middle joint: less u at the same travel
    assert path.front_pair_u_m(0.1, 30.0) < path.front_pair_u_m(0.1, straight)
    limit = path.straight_limit_m()
    assert path.front_pair_u_m(limit, straight) == pytest.approx(DP - SWEPT.wheel_radius_m, abs=1e-12)
    assert path.passed_mouth(limit + 1e-4, straight) and not path.passed_mouth(limit - 1e-4, straight)
    need = required_bend_deg(SWEPT, DP)
    assert not path.passed_mouth(10.0, need)  # once in the exit leg, never late


def test_tee_conditions_of_the_swept_model() -> None:
    tee = PipeTee(entry="main", exit="branch", entry_inclination_deg=0.0, exit_inclination_deg=90.0)
    window, swept = tee_conditions(tee, RobotParams(), DP), tee_conditions(tee, SWEPT, DP)
    assert window.window_m == pytest.approx(0.052) and window.missed_m == pytest.approx(DP)
    assert swept.release_travel_m == pytest.approx(RollingEdge(SWEPT, DP).release_travel_m)
    assert swept.window_m == pytest.approx(FrontPairPath(SWEPT, DP).straight_limit_m())
    assert swept.missed_m == swept.window_m


def _switch_after(robot: RobotParams, extra_ticks: int) -> dict:
    """Course D: drive to the edge, ``extra_ticks`` more under torque control, then eq. (17) at the paper's settings."""
    b = backend("D", robot=robot)
    drive(b, FORWARD, ticks_to_contact_loss(b) + extra_ticks)
    angle_trajectory(b, 60, omega=1.6)
    return b.ground_truth()["traverses"][-1]


@pytest.mark.parametrize("extra_ticks", [20, 30, 40])
def test_a_switch_the_window_calls_late_takes_the_branch_in_the_swept_model(extra_ticks: int) -> None:
    # 20 ticks = 50 mm past the edge: past the 52 mm window once the joint starts to bend
    assert _switch_after(RobotParams(), extra_ticks)["reason"] == "late"
    tr = _switch_after(SWEPT, extra_ticks)
    assert tr["reason"] == "passed" and tr["passed"]


def test_the_swept_model_is_late_when_the_front_pair_reaches_the_far_edge() -> None:
    limit = FrontPairPath(SWEPT, DP).straight_limit_m()
    # the bend needs ~1.5 s to lift the front pair in: a switch 30 mm before the straight limit is still late
    ticks = int((limit - 0.03) / (0.05 * 0.05))
    tr = _switch_after(SWEPT, ticks)
    assert tr["reason"] == "late" and not tr["passed"]
    assert tr["switch_distance_past_loss_m"] < limit  # decided while bending, not at the switch


def test_without_a_switch_the_robot_passes_the_branch_at_the_front_pair_limit() -> None:
    b = backend("D", robot=SWEPT)
    tee = next(sp for sp in b.plant.spans if sp.kind == "tee")
    limit = FrontPairPath(SWEPT, DP).straight_limit_m()
    drive(b, FORWARD, ticks_to_contact_loss(b) + int((limit - 0.01) / (0.05 * 0.05)))
    assert not tee.through  # the head is in the exit leg; the front pair not yet past the mouth
    drive(b, FORWARD, 10)
    assert tee.through
