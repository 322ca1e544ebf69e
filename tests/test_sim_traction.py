"""The traction model of the tee traverse: direction of the margins, the per-traverse μ, a stall in the sensors."""

from __future__ import annotations

import numpy as np
import pytest
from sim_helpers import FORWARD, QUIET, angle_trajectory, backend, drive, ticks_to_contact_loss

from airo_mission.backends.sim.course_geometry import tee_conditions
from airo_mission.backends.sim.traction import (
    FRICTION_CLIP_SIGMAS,
    WHEEL_PAIRS,
    SurfaceFriction,
    bend_reaction_n,
    head_presses_a_wall,
    pressing_normal_force_n,
    sphere_normal_force_n,
    tee_normal_force_n,
    traction_budget,
)
from airo_mission.mission.loader import load_pipe
from airo_mission.mission.model import NoiseOptions
from airo_mission.mission.pipe import PipeTee
from airo_mission.robot.params import RobotParams

R = RobotParams()
N_PAIR = pressing_normal_force_n(R, -1.0)


def _cond(course: str):  # type: ignore[no-untyped-def]
    pipe = load_pipe(f"courses/{course}")
    tee = next(f for _, f in pipe.features if isinstance(f, PipeTee))
    return tee_conditions(tee, R, pipe.inner_diameter_m)


def _margin_n(course: str, mu: float = R.wheel_wall_friction_coefficient, robot: RobotParams = R) -> float:
    c = _cond(course)
    return traction_budget(c, robot, mu, tee_normal_force_n(c, robot, -1.0)).margin_n


def test_normal_forces_are_those_of_eq10() -> None:
    assert N_PAIR == pytest.approx(29.6, abs=0.3)  # eq. (10) just as the head lets go, τ3d = −1 Nm
    assert pressing_normal_force_n(R, -2.0) > N_PAIR
    # nothing in front: the head spring presses nothing, the pairs carry τ3d alone: −τ3d/(L3·sin φ3)
    arm = (R.link3_length_m**2 - 0.016**2) ** 0.5
    assert tee_normal_force_n(_cond("B"), R, -1.0) == pytest.approx(1.0 / arm, rel=0.02)
    assert tee_normal_force_n(_cond("A"), R, -1.0) == pytest.approx(N_PAIR)
    # the spheres: K·(Θnat − θ4)/(L4·sin φ4), 0.6646 Nm/rad · 1.572 rad / 0.1219 m
    assert sphere_normal_force_n(R) == pytest.approx(8.57, abs=0.05)
    # the front body on the tee: ½·|τ3d| over link 3's arm (corner) or link 3 + the head's (far wall)
    assert bend_reaction_n(_cond("B"), R, -1.0) == pytest.approx(0.5 / arm, rel=1e-6)
    assert bend_reaction_n(_cond("A"), R, -1.0) == pytest.approx(0.5 / (arm + 0.1219), rel=1e-3)


def test_no_wall_in_front_leaves_less_margin() -> None:
    assert head_presses_a_wall(_cond("A")) and not head_presses_a_wall(_cond("B"))
    assert not head_presses_a_wall(_cond("C"))  # the head hangs in the opposite leg: nothing to push on
    assert _margin_n("B") < _margin_n("A")
    assert _margin_n("H") < _margin_n("F")  # same climb, with and without a wall in front


def test_climbing_is_harder_than_descending() -> None:
    assert _margin_n("D") < _margin_n("B") < _margin_n("E")  # exit up / level / down
    assert _margin_n("H") < _margin_n("B") < _margin_n("J")  # entry up / level / down
    assert _margin_n("F") < _margin_n("A") < _margin_n("G")


def test_a_level_route_cannot_fail_on_coulomb_friction_alone() -> None:
    """Every force of a level route scales with μ: its margin is μ·(3N − sliding normal forces), > 0 for any μ."""
    for mu in (0.05, 0.3, 0.6, 1.2):
        assert _margin_n("B", mu) == pytest.approx(mu * _margin_n("B", 1.0), rel=1e-9)
        assert _margin_n("B", mu) > 0.0
    c = _cond("B")
    expected = WHEEL_PAIRS * tee_normal_force_n(c, R, -1.0) - sphere_normal_force_n(R) - bend_reaction_n(c, R, -1.0)
    assert _margin_n("B", 1.0) == pytest.approx(expected)


def test_the_climb_sets_the_critical_friction() -> None:
    """μcrit = weight / (3N − sliding normal forces): H lifts link 3 (8.0 N), D lifts the head (4.2 N)."""
    c = _cond("H")
    n = tee_normal_force_n(c, R, -1.0)
    net = WHEEL_PAIRS * n - sphere_normal_force_n(R) - bend_reaction_n(c, R, -1.0)
    mu_crit = R.link3_mass_kg * 9.81 / net
    assert _margin_n("H", mu_crit * 1.001) > 0.0 > _margin_n("H", mu_crit * 0.999)
    assert mu_crit == pytest.approx(0.48, abs=0.01)
    for course in "ABCDEFGHIJ":
        assert _margin_n(course) > 0.0, course  # every course passes at the nominal μ
    for course in "DH":
        assert _margin_n(course, mu=0.2) < 0.0, course  # and a climb fails on a slippery wall
    # the fitted corner drag adds only where nothing is in front
    drag = RobotParams(traverse_corner_resistance_n=5.0)
    assert _margin_n("B", robot=drag) == pytest.approx(_margin_n("B") - 5.0)
    assert _margin_n("A", robot=drag) == pytest.approx(_margin_n("A"))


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
    b = backend("H", robot=slippery, noise=QUIET)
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
    ok = backend("H", noise=QUIET)
    drive(ok, FORWARD, ticks_to_contact_loss(ok) + 1)
    angle_trajectory(ok, 40)
    assert ok.ground_truth()["traverses"][-1]["passed"] is True


def test_friction_spread_does_not_shift_the_other_draws() -> None:
    """μ comes from a spawned child stream: placement, slip and sensor noise are those without it."""

    def frames(sigma_ln: float) -> list[tuple[float, float, float]]:
        b = backend("A", seed=6, noise=NoiseOptions(wall_friction_sigma_ln=sigma_ln))
        return [(f.psi1_deg, f.psi2_deg, f.odometry_m) for f in drive(b, FORWARD, 60)]

    assert frames(0.3) == frames(0.0)


def test_a_level_route_fails_when_the_materials_differ() -> None:
    """Friction per material (issue 28): slippery wheels against a sticky sphere and corner fail a level route."""
    c = _cond("B")
    n = tee_normal_force_n(c, R, -1.0)
    assert traction_budget(c, R, 0.6, n).sufficient
    assert not traction_budget(c, R, 0.15, n, sphere_friction=1.0, corner_friction=0.8).sufficient
    same = traction_budget(c, R, 0.3, n, sphere_friction=0.3, corner_friction=0.3)
    assert same == traction_budget(c, R, 0.3, n)  # one μ on every contact: the old model


def test_descending_needs_a_braking_budget() -> None:
    """Going down, a front body heavier than its sliding resistances must be held by the wheels."""
    c = _cond("J")  # down the vertical main: link 3's weight pulls along the travel
    n = tee_normal_force_n(c, R, -1.0)
    low = traction_budget(c, R, 0.1, n, sphere_friction=0.05, corner_friction=0.05)
    assert low.required_n < 0.0 and low.available_n < -low.required_n and not low.sufficient
    assert traction_budget(c, R, 0.6, n, sphere_friction=0.05, corner_friction=0.05).sufficient


def test_material_draws_are_independent_and_keep_the_wheels_draw() -> None:
    a = SurfaceFriction(0.6, 0.3, np.random.default_rng(4))
    b = SurfaceFriction(0.6, 0.3, np.random.default_rng(4))
    first = a.draw_materials(R)
    assert first.wheel == b.draw()  # the wheels' μ is the one-μ model's draw
    draws = [a.draw_materials(R) for _ in range(400)]
    wheel = np.log([d.wheel for d in draws])
    sphere = np.log([d.sphere for d in draws])
    assert abs(np.corrcoef(wheel, sphere)[0, 1]) < 0.15
    assert np.std(sphere) == pytest.approx(0.3, rel=0.15)
    quiet = SurfaceFriction(0.6, 0.0, np.random.default_rng(4)).draw_materials(R)
    assert (quiet.wheel, quiet.sphere, quiet.corner) == (0.6, 0.6, 0.6)
    odd = SurfaceFriction(0.6, 0.0, np.random.default_rng(4)).draw_materials(R.model_copy(update={"corner_friction_ratio": 0.5}))
    assert odd.corner == pytest.approx(0.3)
