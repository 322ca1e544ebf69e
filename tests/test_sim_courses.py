"""Course geometry, predicted steps, and the traverse model on the ten built-in courses."""

from __future__ import annotations

import pytest
from sim_helpers import BACK, FORWARD, angle_trajectory, backend, drive, ticks_to_contact_loss

from airo_mission.backends.base import Command, Mode
from airo_mission.backends.sim.course_geometry import tee_conditions
from airo_mission.backends.sim.plant import BEND_ROLL_TOLERANCE_DEG
from airo_mission.backends.sim.step_model import predicted_step_deg
from airo_mission.backends.sim.transient import transient_report
from airo_mission.errors import ConfigError
from airo_mission.mission.loader import load_pipe
from airo_mission.mission.pipe import PipeNetwork, PipeTee
from airo_mission.robot.params import RobotParams

COURSES = "ABCDEFGHIJ"
WALL_IN_FRONT = set("ACFGI")


def _tee(course: str) -> PipeTee:
    return next(f for _, f in load_pipe(f"courses/{course}").features if isinstance(f, PipeTee))


@pytest.mark.parametrize(
    ("course", "gamma", "scale"),
    [("A", 0, 0), ("B", 0, 0), ("C", 180, 1), ("D", 0, 1), ("E", 180, 1), ("F", 90, 1), ("G", -90, 1), ("H", 90, 1), ("I", 180, 1), ("J", -90, 1)],
)
def test_in_plane_gravity_of_each_course(course: str, gamma: float, scale: float) -> None:
    c = tee_conditions(_tee(course), RobotParams())
    assert c.gravity_scale == pytest.approx(scale, abs=1e-9)
    if scale:
        assert abs(((c.gamma_deg - gamma) + 180) % 360 - 180) < 1e-6
    assert c.wall_in_front == (course in WALL_IN_FRONT)
    assert c.head_into_opposite_leg == (course == "C")
    assert c.release_travel_m == pytest.approx(RobotParams().sphere_wheel_radius_m)  # one release, every route


def test_windows_come_from_geometry() -> None:
    r = RobotParams()
    c = tee_conditions(_tee("D"), r, 0.104)
    assert c.window_m == pytest.approx(0.104 / 2)  # the head's centre before the exit leg's axis
    assert c.stall_m == pytest.approx(0.104 - r.sphere_wheel_radius_m)
    wider = tee_conditions(_tee("D"), r, 0.127)
    assert wider.window_m > c.window_m


def test_predicted_steps_order_like_table_iii() -> None:
    r = RobotParams()
    steps = {c: predicted_step_deg(load_pipe(f"courses/{c}"), 1, r) for c in COURSES}
    assert min(steps, key=steps.__getitem__) == "D"
    # the gravity preload lowers D below the bare partial model at gamma = 0
    assert steps["D"] < transient_report(r)["delta_psi2_deg"] - 0.05
    # one release for every route: the wall in front changes nothing in the step (A and B: both s = 0)
    assert steps["A"] == pytest.approx(steps["B"], abs=1e-12)
    for t in (0.3, 0.6, 0.7, 1.0):
        a = predicted_step_deg(load_pipe("courses/A"), 1, r, at_s=t)
        assert a == pytest.approx(predicted_step_deg(load_pipe("courses/B"), 1, r, at_s=t), abs=1e-12)
    assert steps["D"] < steps["H"] and steps["D"] < steps["B"]
    assert all(steps[c] >= 1.4 for c in WALL_IN_FRONT), steps
    assert all(s > 0.8 for s in steps.values())


def test_predicted_step_rejects_a_non_tee() -> None:
    with pytest.raises(ConfigError):
        predicted_step_deg(load_pipe("courses/D"), 0, RobotParams())


def test_contact_loss_shows_as_a_positive_step_in_psi2() -> None:
    b = backend("D")
    n = ticks_to_contact_loss(b)
    before = drive(b, FORWARD, n - 1)[-1].psi2_deg
    after = drive(b, FORWARD, 19)  # the sphere leaves the edge 0.65 s after it, then 0.3 s of transient
    gt = b.ground_truth()
    assert len(gt["contact_losses"]) == 1 and gt["contact_losses"][0]["tee_index"] == 1
    assert after[-1].psi2_deg - before > 0.8
    assert after[-1].psi2_deg - before == pytest.approx(gt["contact_losses"][0]["delta_psi2_deg"], abs=0.5)


def test_early_switch_passes_into_the_exit_leg() -> None:
    b = backend("D")
    drive(b, FORWARD, ticks_to_contact_loss(b) + 2)
    frames = angle_trajectory(b, 80)
    gt = b.ground_truth()
    assert gt["traverses"][-1]["passed"] is True
    assert frames[-1].odometry_m > frames[0].odometry_m + 0.15
    drive(b, FORWARD, 20)
    assert b.ground_truth()["segment_index"] == 2


def test_late_switch_fails_in_the_sensors() -> None:
    b = backend("D")
    drive(b, FORWARD, ticks_to_contact_loss(b) + 24)  # 1.2 s after contact loss: 60 mm, past Dp/2
    frames = angle_trajectory(b, 30)
    tr = b.ground_truth()["traverses"][-1]
    assert tr["passed"] is False and tr["reason"] == "late"
    assert frames[-1].odometry_m - frames[5].odometry_m < 1e-9  # wheels slip, no progress
    r = RobotParams()
    psi2d = r.pot2_gear_ratio * 30.0  # where the trajectory is by then
    assert psi2d - frames[-1].psi2_deg > 40.0  # the joint cannot follow
    assert frames[-1].wheel_speed_mps == pytest.approx(0.05)


def test_switch_before_the_junction_is_a_false_trigger() -> None:
    b = backend("B")
    drive(b, FORWARD, 20)
    frames = angle_trajectory(b, 10)
    tr = b.ground_truth()["traverses"][-1]
    assert tr["reason"] == "false_trigger" and tr["passed"] is False
    assert frames[-1].odometry_m == pytest.approx(frames[1].odometry_m)


def test_wall_in_front_stalls_without_switching_then_passes() -> None:
    b = backend("A")
    frames = drive(b, FORWARD, ticks_to_contact_loss(b) + 60)
    assert frames[-1].odometry_m == pytest.approx(frames[-20].odometry_m)  # stalled at the far wall
    angle_trajectory(b, 80)
    assert b.ground_truth()["traverses"][-1]["passed"] is True


def test_no_wall_in_front_misses_the_branch_and_keeps_going() -> None:
    b = backend("B")
    frames = drive(b, FORWARD, ticks_to_contact_loss(b) + 60)
    assert frames[-1].odometry_m > frames[-20].odometry_m + 0.04
    assert b.ground_truth()["segment_index"] == 1  # still on the main line at the tee


def test_reversing_restores_contact_for_a_new_attempt() -> None:
    b = backend("B")
    base = drive(b, FORWARD, 5)[-1].psi2_deg
    drive(b, FORWARD, ticks_to_contact_loss(b) + 20)
    drive(b, BACK, 40)
    f = drive(b, FORWARD, 2)[-1]
    assert f.psi2_deg == pytest.approx(base, abs=0.05)
    drive(b, FORWARD, 40)
    assert len(b.ground_truth()["contact_losses"]) == 2


def _bend_pipe() -> PipeNetwork:
    return PipeNetwork.model_validate(
        {
            "name": "bend",
            "inner_diameter_m": 0.104,
            "segments": [
                {"straight": {"length_m": 0.2}},
                {"bend": {"angle_deg": 90, "radius_m": 0.15, "plane_deg": 90}},
                {"straight": {"length_m": 0.5}},
            ],
        }
    )


def test_bend_passes_only_with_the_roll_aligned() -> None:
    from airo_mission.backends.sim.backend import SimBackend
    from airo_mission.mission.model import SimOptions

    b = SimBackend(_bend_pipe(), RobotParams(), SimOptions())
    b.open()
    stuck = drive(b, FORWARD, 200)[-1]
    assert stuck.odometry_m < 0.21
    ticks = int((90 - BEND_ROLL_TOLERANCE_DEG / 2) / 30.0 / 0.05) + 1
    rolled = drive(b, Command(Mode.TORQUE, torque_nm=-1.0, roll_rate_deg_s=30.0), ticks)[-1]
    assert abs(rolled.roll_deg - 90.0) <= BEND_ROLL_TOLERANCE_DEG
    through = drive(b, FORWARD, 200)[-1]
    assert through.odometry_m > 0.5


def test_torque_loop_restores_tau3_while_psi2_stays_raised() -> None:
    from airo_mission.robot.sensing import tau3_nm

    r = RobotParams()
    b = backend("D")
    before = drive(b, FORWARD, ticks_to_contact_loss(b) - 1)[-1]
    first = drive(b, FORWARD, 14)[-1]  # the sphere leaves the edge (0.65 s)
    later = drive(b, FORWARD, 20)[-1]
    assert later.psi2_deg - before.psi2_deg > 1.0
    # the PI loop moves the motor: ψ1 follows ψ2 so that τ3 returns to τ3d
    assert tau3_nm(later.psi1_deg, later.psi2_deg, r) == pytest.approx(-1.0, abs=0.005)
    assert later.psi1_deg - before.psi1_deg == pytest.approx(
        r.pot1_gear_ratio / r.pot2_gear_ratio * (later.psi2_deg - before.psi2_deg), abs=0.01
    )
    assert abs(tau3_nm(first.psi1_deg, first.psi2_deg, r) + 1.0) < 0.2


def test_swinging_reading_gives_a_larger_step() -> None:
    from sim_helpers import QUIET

    from airo_mission.backends.sim.backend import SimBackend
    from airo_mission.mission.model import SimOptions

    steps = {}
    for reading in ("held", "swinging"):
        b = SimBackend(load_pipe("courses/D"), RobotParams(), SimOptions(noise=QUIET), reading=reading)
        b.open()
        drive(b, FORWARD, ticks_to_contact_loss(b) + 30)
        steps[reading] = b.ground_truth()["contact_losses"][0]["delta_psi2_deg"]
    assert steps["swinging"] > steps["held"]
