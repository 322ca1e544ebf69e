"""The head sphere rolling over the edge: the release against its derivation (docs/simulator.md, "Contact release")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from airo_mission.backends.sim.contact_loss import ContactLossInputs, ContactLossModel
from airo_mission.backends.sim.course_geometry import tee_conditions
from airo_mission.backends.sim.edge_release import EdgeGeometry, release_travel_m, released_share
from airo_mission.backends.sim.step_model import build_step_curve
from airo_mission.mission.loader import load_pipe
from airo_mission.mission.pipe import PipeTee
from airo_mission.robot.params import RobotParams

R = RobotParams()
DP = 0.104


def _cond(course: str):  # type: ignore[no-untyped-def]
    tee = next(f for _, f in load_pipe(f"courses/{course}").features if isinstance(f, PipeTee))
    return tee_conditions(tee, R, DP)


def test_lever_arms_are_the_straight_posture() -> None:
    g = EdgeGeometry(R, DP)
    hs = R.wheel_pair_width_m - 2 * R.wheel_radius_m  # 0.016
    assert g.a_m == pytest.approx(DP / 2 - R.sphere_wheel_radius_m + hs / 2)  # 0.0275
    assert g.b_m == pytest.approx(math.sqrt(R.link4_length_m**2 - 0.0275**2))  # 0.1219
    # G(0) = (b + L3·sin φ3)/b, G(90°) = (a − Hs)/a
    assert float(g.moment_ratio(0.0)) == pytest.approx((g.b_m + math.sqrt(0.1**2 - hs**2)) / g.b_m)
    assert float(g.moment_ratio(math.pi / 2)) == pytest.approx((g.a_m - hs) / g.a_m)


def test_share_closed_form() -> None:
    """ρ(y) = (G(0) − G(β))/(G(0) − G(90°)), sin β = y/Rr, at a hand-computed point."""
    g = EdgeGeometry(R, DP)
    y = 0.0114  # the old rim's 11.4 mm
    beta = math.asin(y / R.sphere_wheel_radius_m)
    s, c = math.sin(beta), math.cos(beta)
    hs = 0.016
    lu = math.sqrt(0.1**2 - hs**2)
    gb = ((g.a_m - hs) * s + (g.b_m + lu) * c) / (g.a_m * s + g.b_m * c)
    g0, g90 = (g.b_m + lu) / g.b_m, (g.a_m - hs) / g.a_m
    assert float(released_share(y, R, DP)) == pytest.approx((g0 - gb) / (g0 - g90), rel=1e-9)
    assert float(released_share(y, R, DP)) == pytest.approx(0.078, abs=0.002)  # PHYSICS.md: ~8% after 11.4 mm


def test_share_rises_from_the_edge_to_one_sphere_radius() -> None:
    ys = np.linspace(-0.01, 0.05, 601)
    rho = released_share(ys, R, DP)
    assert rho[ys <= 0].max() == 0.0
    assert np.all(np.diff(rho) >= -1e-12)
    assert rho[ys >= R.sphere_wheel_radius_m].min() == 1.0
    assert float(released_share(0.9 * R.sphere_wheel_radius_m, R, DP)) < 0.5  # most comes at the very end
    assert release_travel_m(R) == R.sphere_wheel_radius_m
    bigger = RobotParams(sphere_wheel_radius_m=0.04)
    assert float(released_share(0.03, bigger, DP)) < float(released_share(0.03, R, DP))


def test_a_fast_robot_sees_the_paper_s_sudden_loss() -> None:
    """At a speed where the sphere leaves the edge within one grid step, n3(t) is the partial model's."""
    cond = _cond("D")
    curve = build_step_curve(cond, R, -1.0, speed_mps=100.0)
    model = ContactLossModel(R, ContactLossInputs(gamma_deg=cond.gamma_deg, gravity_scale=cond.gravity_scale))
    ts = np.arange(0.01, 1.0, 0.01)
    idx = np.round(ts / curve.dt_s).astype(int)
    # the whole share is released in the first grid step, so the response starts one step late
    assert np.max(np.abs(curve.n3_n[idx] - model.n3(ts - curve.dt_s))) < 0.01


def test_a_slow_robot_releases_quasi_statically() -> None:
    """Slow against the transient (~0.1 s), the drop follows the geometry: n3 ≈ n0 − ρ(v·t)·(n0 − n3_settled)."""
    cond = _cond("B")
    v = 0.002  # 16 s over the edge
    curve = build_step_curve(cond, R, -1.0, speed_mps=v)
    model = ContactLossModel(R, ContactLossInputs(gamma_deg=cond.gamma_deg, gravity_scale=cond.gravity_scale))
    n0, nf = model.n3_initial_n, model.n3_final_n
    ts = np.arange(0.5, 0.85 * R.sphere_wheel_radius_m / v, 0.5)
    expected = n0 - released_share(v * ts, R, DP) * (n0 - nf)
    got = curve.n3_n[np.round(ts / curve.dt_s).astype(int)]
    assert np.max(np.abs(got - expected)) < 0.1
    assert curve.release_s == pytest.approx(R.sphere_wheel_radius_m / v)
    assert curve.n3_n[-1] == pytest.approx(nf, abs=0.05)


def test_the_release_is_the_same_with_and_without_a_wall_in_front() -> None:
    """A (branch → main, wall in front) and B (main → branch) lie in a horizontal plane: one release, one step."""
    a, b = build_step_curve(_cond("A"), R), build_step_curve(_cond("B"), R)
    assert np.array_equal(a.theta3_change_deg, b.theta3_change_deg)
    # and the step is small while the sphere rides the edge, full once it has left
    assert b.at(0.3) * R.pot2_gear_ratio < 0.3
    assert b.at(b.release_s + 0.2) * R.pot2_gear_ratio > 2.0


def test_standing_at_the_edge_releases_nothing() -> None:
    curve = build_step_curve(_cond("B"), R, speed_mps=0.0)
    assert np.all(curve.theta3_change_deg == 0.0)
    assert math.isinf(curve.release_s)
