"""Scoring a detection by what really fails an attempt: the deadline, the oracle's level, the lag probe."""

from __future__ import annotations

import statistics

import pytest
from bench_helpers import load_bench
from sim_helpers import QUIET

from airo_mission.backends.base import Command, Mode
from airo_mission.backends.sim.backend import SimBackend
from airo_mission.backends.sim.course_geometry import tee_conditions
from airo_mission.backends.sim.traverse import allowed_travel_m
from airo_mission.control.trajectory import cosine_angle_deg
from airo_mission.detection.deadline import (
    TICK_S,
    deadline_s,
    in_time,
    per_sample_level,
    rate,
    window_level,
)
from airo_mission.mission.loader import load_pipe
from airo_mission.mission.model import SimOptions
from airo_mission.mission.pipe import PipeTee
from airo_mission.robot.params import robot_profile

ROBOT = robot_profile("airo-5.2")


bench = load_bench("bench_detection")


def test_the_deadline_is_the_distance_budget_less_one_tick_and_the_bend_lag() -> None:
    assert deadline_s(0.026, 0.05, 0.25) == pytest.approx(0.52 - 0.05 - 0.25)
    assert deadline_s(0.026, 0.025, 0.30) == pytest.approx(1.04 - 0.05 - 0.30)
    assert deadline_s(0.026, 0.05, 0.25, command_delay_s=0.0) == pytest.approx(0.27)
    with pytest.raises(ValueError):
        deadline_s(0.026, 0.0, 0.25)


def test_in_time_is_inclusive_and_one_tick_late_is_late() -> None:
    d = deadline_s(0.026, 0.05, 0.25)
    assert in_time(d, d) and in_time(0.0, d)
    assert not in_time(d + TICK_S, d)
    assert not in_time(d + 1e-5, d)
    assert not in_time(-0.01, d)  # before the contact loss: a false trigger, not a detection


def test_the_oracle_spends_the_window_level_not_the_per_sample_level() -> None:
    alpha = 2.5e-5
    assert window_level(alpha, 1) == pytest.approx(alpha)
    assert window_level(alpha, 4) == pytest.approx(1 - (1 - alpha) ** 4)
    assert window_level(alpha, 4) == pytest.approx(4 * alpha, rel=1e-4)
    assert per_sample_level(window_level(alpha, 4), 4) == pytest.approx(alpha)
    nd = statistics.NormalDist()
    snr = 4.5
    four = bench.oracle_detect_probability(snr, alpha, 4)
    assert four == pytest.approx(nd.cdf(snr - nd.inv_cdf(1 - window_level(alpha, 4))))
    assert four > bench.oracle_detect_probability(snr, alpha, 1) == pytest.approx(nd.cdf(snr - nd.inv_cdf(1 - alpha)))
    assert bench.oracle_detect_probability(snr, alpha, 0) == 0.0
    assert rate(1, 4) == 0.25 and rate(0, 0) is None


def _outcome(course: str, ticks_after_loss: int, omega: float) -> tuple[str, float]:
    """(traverse reason, trigger latency) with the trigger ``ticks_after_loss`` ticks after contact loss."""
    sim = SimBackend(load_pipe(f"courses/{course}"), ROBOT, SimOptions(seed=1, noise=QUIET), control_torque_nm=-1.0)
    drive = Command(Mode.TORQUE, torque_nm=-1.0, wheel_speed_mps=0.05)
    trigger, latency = None, 0.0
    with sim:
        for i in range(2000):
            if trigger is not None and i > trigger + 1:  # as the tbranch step: angle control one tick later
                theta3d = cosine_angle_deg((i - trigger - 1) * TICK_S, 35.0, 15.0, omega)
                sim.send(Command(Mode.ANGLE, torque_nm=-1.0, angle_deg=theta3d, wheel_speed_mps=0.05))
            else:
                sim.send(drive)
            frame = sim.read()
            truth = sim.ground_truth()
            if trigger is None and truth["contact_losses"]:
                trigger = i + ticks_after_loss
            if trigger is not None and i == trigger:
                latency = frame.t_s - truth["contact_losses"][0]["t_s"]
            if truth["traverses"]:
                return truth["traverses"][0]["reason"], latency
    raise AssertionError("no traverse")


@pytest.mark.parametrize(("course", "omega"), [("D", 1.6), ("H", 1.2)])
def test_the_deadline_separates_the_simulators_passed_and_late_attempts(course: str, omega: float) -> None:
    lag = bench.bend_lag_s(course, ROBOT, omega)
    # decided at tick ends: a whole number of ticks (0.25 s on D, 0.30 s on H, as at 42c4cd5)
    assert 0.0 < lag <= 0.5 and abs(lag / TICK_S - round(lag / TICK_S)) < 1e-6
    pipe = load_pipe(f"courses/{course}")
    tee = next(seg for _, seg in pipe.features if isinstance(seg, PipeTee))
    allowed = allowed_travel_m(tee_conditions(tee, ROBOT, pipe.inner_diameter_m))
    # no wall in front: the head's centre before the exit leg's axis, Dp/2 past the edge (52 mm; Dp/4 before
    # the derived physics of issue 17 item 1), so the deadline is ~0.74 s on D and ~0.69 s on H: 14-15 ticks
    assert allowed == pytest.approx(pipe.inner_diameter_m / 2)
    d = deadline_s(allowed, 0.05, lag)
    seen = set()
    for k in range(0, 21):
        reason, latency = _outcome(course, k, omega)
        assert reason in ("passed", "late", "traction")
        assert (reason != "late") == in_time(latency, d), (k, latency, d, reason)
        seen.add(reason == "late")
    assert seen == {True, False}  # both sides of the deadline were tried
