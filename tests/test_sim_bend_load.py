"""The bend's dynamic load against its derivation, and a bend the motor cannot follow failing in the simulator."""

from __future__ import annotations

import math

import pytest
from sim_helpers import FORWARD, angle_trajectory, backend, drive, ticks_to_contact_loss

from airo_mission.backends.sim.bend_load import (
    bend_demand,
    clearance_lag_deg,
    front_inertia_kg_m2,
    gravity_moment_nm,
    motor_rate_limit_rad_s,
    static_bend_load_nm,
)
from airo_mission.backends.sim.course_geometry import tee_conditions
from airo_mission.mission.loader import load_pipe
from airo_mission.mission.pipe import PipeTee
from airo_mission.robot.geometry import straight_posture
from airo_mission.robot.params import RobotParams

R = RobotParams()


def _cond(course: str):  # type: ignore[no-untyped-def]
    tee = next(f for _, f in load_pipe(f"courses/{course}").features if isinstance(f, PipeTee))
    return tee_conditions(tee, R, 0.104)


def test_front_inertia_by_parallel_axes() -> None:
    th4 = math.radians(straight_posture(R).theta4_deg)
    i3 = 0.815 * (0.06**2 + 0.1**2 / 12)
    r4 = 0.1**2 + 0.064**2 + 2 * 0.1 * 0.064 * math.cos(th4)
    i4 = 0.002962 - 0.426 * 0.064**2 + 0.426 * r4
    assert front_inertia_kg_m2(R) == pytest.approx(i3 + i4, rel=1e-12)
    assert 0.015 < front_inertia_kg_m2(R) < 0.02


def test_inertial_torque_is_alpha_omega_squared() -> None:
    alpha = math.radians(35.0)
    for omega in (1.2, 1.6, 2.3):
        d = bend_demand(_cond("B"), R, 35.0, omega)
        assert d.inertial_peak_nm == pytest.approx(front_inertia_kg_m2(R) * alpha * omega**2)
        assert d.peak_rate_rad_s == pytest.approx(alpha * omega)
    assert bend_demand(_cond("B"), R, 35.0, 1.6).inertial_peak_nm < 0.03  # small next to gravity and pressing


def test_gravity_moment_is_eq10s_term_in_the_turn_direction() -> None:
    phi3 = math.radians(straight_posture(R).phi3_deg)
    m = (0.815 * 0.06 + 0.426 * 0.1) * 9.81
    assert gravity_moment_nm(_cond("D"), R) == pytest.approx(m * math.sin(phi3))  # γ = 0: lifting the front
    assert gravity_moment_nm(_cond("E"), R) == pytest.approx(-m * math.sin(phi3), abs=1e-9)  # γ = 180°: it helps
    assert gravity_moment_nm(_cond("B"), R) == 0.0
    assert static_bend_load_nm(_cond("B"), R, -1.0) == pytest.approx(-0.5)


def test_motor_torque_speed_line() -> None:
    assert motor_rate_limit_rad_s(R, 0.0) == pytest.approx(1.43)
    assert motor_rate_limit_rad_s(R, 7.5) == pytest.approx(0.715)
    assert motor_rate_limit_rad_s(R, -15.0) == 0.0
    assert motor_rate_limit_rad_s(R, 20.0) == 0.0


def test_the_paper_s_bends_are_within_the_motor_and_a_fast_one_is_not() -> None:
    for course, omega in (("D", 1.6), ("H", 1.2), ("E", 1.6)):
        assert bend_demand(_cond(course), R, 35.0, omega).followable, course
    near = bend_demand(_cond("D"), R, 35.0, 2.3)
    assert near.peak_rate_rad_s < R.joint_speed_rad_s  # within Table I's no-load speed ...
    assert not near.followable  # ... but not quite at the torque the bend needs (the joint lags a little)
    assert near.peak_torque_nm < R.max_continuous_torque_nm  # the speed limit binds, not the torque
    assert bend_demand(_cond("D"), R, 35.0, 2.6).rate_shortfall_rad_s > near.rate_shortfall_rad_s + 0.15


def test_clearance_lag_from_the_opening() -> None:
    # (Dp − 2Rr)/2 over the head's distance from the middle joint (≈ 0.221 m)
    assert clearance_lag_deg(R) == pytest.approx(math.degrees(0.0195 / 0.2210), rel=0.01)


def _bend(course: str, omega: float) -> dict:
    b = backend(course)
    drive(b, FORWARD, ticks_to_contact_loss(b) + 14)  # the sphere has just left the edge
    angle_trajectory(b, int(math.pi / omega / b.period_s) + 4, omega=omega)
    return b.ground_truth()["traverses"][-1]


def test_a_bend_the_motor_cannot_follow_fails() -> None:
    """Within the head's clearance a small lag passes (ω = 2.3: < 3°); beyond the motor's speed it jams."""
    for course in "BD":
        assert _bend(course, 1.6)["passed"] is True
        assert _bend(course, 2.3)["passed"] is True
        for omega in (2.6, 3.0):
            tr = _bend(course, omega)
            assert tr["passed"] is False and tr["reason"] == "tracking", (course, omega)
