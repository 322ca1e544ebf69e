"""The traction model of the tee traverse: direction of the margins, the per-traverse μ, a stall in the sensors."""

from __future__ import annotations

import numpy as np
import pytest
from sim_helpers import FORWARD, QUIET, angle_trajectory, backend, drive, ticks_to_contact_loss

from airo_mission.backends.sim.course_geometry import tee_conditions
from airo_mission.backends.sim.traction import (
    FRICTION_CLIP_SIGMAS,
    SurfaceFriction,
    pairs_in_contact,
    pressing_normal_force_n,
    traction_budget,
)
from airo_mission.mission.loader import load_pipe
from airo_mission.mission.model import NoiseOptions
from airo_mission.mission.pipe import PipeTee
from airo_mission.robot.params import RobotParams

R = RobotParams()
N_PAIR = pressing_normal_force_n(R, -1.0)


def _margin_n(course: str, mu: float = R.wheel_wall_friction_coefficient) -> float:
    pipe = load_pipe(f"courses/{course}")
    tee = next(f for _, f in pipe.features if isinstance(f, PipeTee))
    return traction_budget(tee_conditions(tee, R, pipe.inner_diameter_m), R, mu, N_PAIR).margin_n


def _cond(course: str):  # type: ignore[no-untyped-def]
    pipe = load_pipe(f"courses/{course}")
    tee = next(f for _, f in pipe.features if isinstance(f, PipeTee))
    return tee_conditions(tee, R, pipe.inner_diameter_m)


def test_pressing_normal_force_follows_the_torque() -> None:
    assert N_PAIR == pytest.approx(29.6, abs=0.3)  # eq. (10) at γ-free, τ3d = −1 Nm
    assert pressing_normal_force_n(R, -2.0) > N_PAIR


def test_no_wall_in_front_leaves_less_margin() -> None:
    assert pairs_in_contact(_cond("A")) == 3 and pairs_in_contact(_cond("B")) == 2
    assert pairs_in_contact(_cond("C")) == 2  # the head hangs in the opposite leg: nothing to push on
    assert _margin_n("B") < _margin_n("A")
    assert _margin_n("H") < _margin_n("F")  # same climb, with and without a wall in front


def test_climbing_is_harder_than_descending() -> None:
    assert _margin_n("D") < _margin_n("B") < _margin_n("E")  # exit up / level / down
    assert _margin_n("H") < _margin_n("B") < _margin_n("J")  # entry up / level / down
    assert _margin_n("F") < _margin_n("A") < _margin_n("G")


def test_every_course_passes_at_the_nominal_friction_and_fails_on_a_slippery_wall() -> None:
    for course in "ABCDEFGHIJ":
        assert _margin_n(course) > 0.0, course
    for course in "BCDEH":  # nothing in front to push on, not helped enough by gravity
        assert _margin_n(course, mu=0.3) < 0.0, course


def test_friction_draws_are_lognormal_around_the_nominal() -> None:
    f = SurfaceFriction(0.6, 0.3, np.random.default_rng(4))
    mus = np.array([f.draw() for _ in range(2000)])  # several blocks
    assert np.median(mus) == pytest.approx(0.6, rel=0.05)
    assert np.std(np.log(mus)) == pytest.approx(0.3, rel=0.1)
    assert mus.max() <= 0.6 * np.exp(0.3 * FRICTION_CLIP_SIGMAS) + 1e-12
    g = SurfaceFriction(0.6, 0.3, np.random.default_rng(4))
    assert [g.draw() for _ in range(40)] == list(mus[:40])  # same seed, same draws


def test_zero_spread_takes_no_draw() -> None:
    a, b = np.random.default_rng(9), np.random.default_rng(9)
    f = SurfaceFriction(0.6, 0.0, a)
    assert f.draw() == 0.6
    assert a.standard_normal() == b.standard_normal()


def test_friction_per_traverse_is_deterministic_per_seed() -> None:
    def run(seed: int) -> tuple[list, list]:
        b = backend("B", seed=seed, noise=NoiseOptions(wheel_slip_sigma=0.0))
        frames = drive(b, FORWARD, ticks_to_contact_loss(b) + 1) + angle_trajectory(b, 40)
        return [(f.psi2_deg, f.odometry_m) for f in frames], b.ground_truth()["traverses"]

    first = run(3)
    assert first == run(3)
    assert first[1] and first[1][0]["friction"] is not None
    assert first[1][0]["friction"] != run(4)[1][0]["friction"]


def test_traction_failure_stalls_odometry_while_the_wheels_turn() -> None:
    slippery = RobotParams(wheel_wall_friction_coefficient=0.25)
    b = backend("B", robot=slippery, noise=QUIET)
    drive(b, FORWARD, ticks_to_contact_loss(b) + 1)  # an early switch: geometrically fine
    frames = angle_trajectory(b, 40)
    tr = b.ground_truth()["traverses"][-1]
    assert tr["passed"] is False and tr["reason"] == "traction"
    assert tr["friction"] == pytest.approx(0.25)
    assert frames[-1].odometry_m - frames[10].odometry_m < 1e-9  # no progress
    assert frames[-1].wheel_speed_mps == pytest.approx(0.05)  # while the wheels are driven
    psi2d = slippery.pot2_gear_ratio * 30.0
    assert psi2d - frames[-1].psi2_deg > 40.0  # the joint cannot follow
    # the same switch on a normal wall passes
    ok = backend("B", noise=QUIET)
    drive(ok, FORWARD, ticks_to_contact_loss(ok) + 1)
    angle_trajectory(ok, 40)
    assert ok.ground_truth()["traverses"][-1]["passed"] is True


def test_friction_spread_does_not_shift_the_other_draws() -> None:
    """μ comes from a spawned child stream: placement, slip and sensor noise are those without it."""

    def frames(sigma_ln: float) -> list[tuple[float, float, float]]:
        b = backend("A", seed=6, noise=NoiseOptions(wall_friction_sigma_ln=sigma_ln))
        return [(f.psi1_deg, f.psi2_deg, f.odometry_m) for f in drive(b, FORWARD, 60)]

    assert frames(0.3) == frames(0.0)
