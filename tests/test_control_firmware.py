"""The joint firmware model: torque PI (eqs 15-16), angle PID (eqs 13-14), limits, watchdog."""

from __future__ import annotations

import math

import pytest

from airo_mission.backends.base import Command, Mode
from airo_mission.backends.sim.firmware import WATCHDOG_S, JointFirmware
from airo_mission.control.trajectory import cosine_angle_deg
from airo_mission.robot.params import RobotParams

R = RobotParams()
DT = 1e-3


def test_torque_loop_settles_on_the_target_twist() -> None:
    fw = JointFirmware(R, theta3in_deg=-18.41)
    fw.receive(Command(Mode.TORQUE, torque_nm=-1.5), 0.0)
    theta3 = fw.run(1000, DT, lambda th_in, k: -18.41)
    assert fw.tau3_nm(theta3) == pytest.approx(-1.5, abs=1e-3)
    assert fw.is_quiescent(theta3, tol=1e-3)


def test_angle_loop_tracks_the_cosine_trajectory() -> None:
    fw = JointFirmware(R, theta3in_deg=-20.0)
    errors = []
    theta3 = -20.0
    for tick in range(60):
        t = tick * 0.05
        fw.receive(Command(Mode.ANGLE, angle_deg=cosine_angle_deg(t, 35, 15, 1.6)), t)
        theta3 = fw.run(50, DT, lambda th_in, k: th_in)  # a free joint
        errors.append(abs(theta3 - cosine_angle_deg(t + 0.05, 35, 15, 1.6)))
    assert max(errors[10:]) < 6.0
    assert theta3 == pytest.approx(cosine_angle_deg(3.0, 35, 15, 1.6), abs=6.0)


def test_motor_rate_is_limited_to_the_joint_speed() -> None:
    fw = JointFirmware(R, theta3in_deg=0.0)
    fw.receive(Command(Mode.ANGLE, angle_deg=80.0), 0.0)
    theta3 = fw.run(100, DT, lambda th_in, k: th_in)
    assert theta3 == pytest.approx(math.degrees(R.joint_speed_rad_s) * 0.1, rel=0.02)


def test_blocked_joint_stalls_the_motor_at_peak_torque() -> None:
    fw = JointFirmware(R, theta3in_deg=-18.41)
    fw.receive(Command(Mode.ANGLE, angle_deg=50.0), 0.0)
    # on the motor's torque-speed line the rate falls as the torque rises: the stall is approached with
    # time constant (τpeak/Ke)/ω_nl = 46.9°/81.9°/s = 0.57 s; 10 s is 17 of them
    theta3 = fw.run(10000, DT, lambda th_in, k: -18.41)
    assert fw.tau3_nm(theta3) == pytest.approx(R.peak_torque_nm, rel=1e-6)
    assert fw.tau3_nm(theta3) <= R.peak_torque_nm
    assert fw.faults(theta3) & 1  # OVER_TORQUE


def test_watchdog_and_modes() -> None:
    fw = JointFirmware(R, theta3in_deg=0.0)
    fw.receive(Command(Mode.TORQUE, torque_nm=-1.0, wheel_speed_mps=0.2), 0.0)
    assert fw.wheel_speed_cmd_mps == pytest.approx(R.max_speed_mps)
    fw.check_watchdog(WATCHDOG_S / 2)
    assert fw.mode == Mode.TORQUE
    fw.check_watchdog(WATCHDOG_S)
    assert fw.mode == Mode.BRAKE and fw.watchdog_tripped and fw.wheel_speed_cmd_mps == 0.0
    before = fw.theta3in_deg
    fw.run(50, DT, lambda th_in, k: th_in + 3.0)
    assert fw.theta3in_deg == before  # braked: the motor holds


def _reference(fw: JointFirmware, mode: Mode, n: int, joint) -> list[float]:  # type: ignore[no-untyped-def]
    """The firmware loop written with control/pid.py's methods and setpoint laws, step by step."""
    from airo_mission.control.pid import (
        PIController,
        PIDController,
        psi1_error_deg,
        psi2_target_deg,
    )

    g, r = fw.gains, R
    r1, r2 = r.pot1_gear_ratio, r.pot2_gear_ratio
    rmax = math.degrees(r.joint_speed_rad_s)
    twist = r.peak_torque_nm / r.sea_stiffness_nm_per_deg
    pi = PIController(g.torque_kp, g.torque_ki, rmax * r1 / g.torque_ki)
    pid = PIDController(g.angle_kp, g.angle_ki, g.angle_kd, rmax * r2 / g.angle_ki)
    th_in = fw.theta3in_deg
    theta3 = joint(th_in, 0)
    out = []
    for k in range(1, n + 1):
        if mode is Mode.TORQUE:
            rate = pi.update(psi1_error_deg(theta3, th_in, fw.command.torque_nm / r.sea_stiffness_nm_per_deg, r1),
                             DT) / r1
        else:
            psi2 = r2 * theta3
            rate = pid.update(psi2_target_deg(fw.command.angle_deg, r2) - psi2, psi2, DT) / r2
        # the motor's torque-speed line (sim/bend_load.py): driving with the SEA torque it delivers, it slows
        frac = (th_in - theta3) * (1.0 / twist)
        up = rmax if frac <= 0.0 else rmax * (1.0 - frac) if frac < 1.0 else 0.0
        down = rmax if frac >= 0.0 else rmax * (1.0 + frac) if frac > -1.0 else 0.0
        rate = max(-down, min(up, rate))
        th_in = max(theta3 - twist, min(theta3 + twist, th_in + rate * DT))
        theta3 = joint(th_in, k)
        out.append(th_in)
    return out


@pytest.mark.parametrize(
    ("command", "joint"),
    [
        (Command(Mode.TORQUE, torque_nm=-1.5), lambda th_in, k: -18.41 + 0.002 * k),  # a joint that drifts
        (Command(Mode.ANGLE, angle_deg=12.0), lambda th_in, k: 0.8 * th_in),  # a compliant joint
    ],
)
def test_the_unrolled_loop_equals_control_pid_step_for_step(command: Command, joint) -> None:  # type: ignore[no-untyped-def]
    """The firmware's 1 kHz loop is control/pid.py's PI/PID (eqs 13-16) unrolled: same numbers, exactly."""
    fw = JointFirmware(R, theta3in_deg=-20.0)
    fw.receive(command, 0.0)
    want = _reference(fw, command.mode, 400, joint)
    got = []
    for k in range(400):  # one step at a time: the controllers carry the state between calls
        fw.run(1, DT, lambda th_in, j, k=k: joint(th_in, k + j))
        got.append(fw.theta3in_deg)
    assert got == want


def test_the_loops_are_control_pid_controllers() -> None:
    """The firmware runs control/pid.py's PI and PID (eqs 14, 16), not a copy of them."""
    from airo_mission.control.pid import PIController, PIDController

    fw = JointFirmware(R, theta3in_deg=-18.41)
    assert isinstance(fw.torque_pi, PIController) and isinstance(fw.angle_pid, PIDController)
    fw.receive(Command(Mode.TORQUE, torque_nm=-1.5), 0.0)
    fw.torque_pi = PIController(kp=0.0, ki=0.0)  # the controller's gains are the loop's: none, no motion
    fw.run(500, DT, lambda th_in, k: -18.41)
    assert fw.theta3in_deg == -18.41
    # the anti-windup limit lets the integral ask for at most the joint's rate limit (Table I)
    fw2 = JointFirmware(R, theta3in_deg=-18.41)
    limit = fw2.torque_pi.integral_limit * fw2.gains.torque_ki / R.pot1_gear_ratio
    assert limit == pytest.approx(math.degrees(R.joint_speed_rad_s))
    fw2.receive(Command(Mode.ANGLE, angle_deg=40.0), 0.0)
    fw2.run(3000, DT, lambda th_in, k: -18.41)  # a blocked joint: the integral winds up to its clamp
    assert abs(fw2.angle_pid.integral) == pytest.approx(fw2.angle_pid.integral_limit)
