"""The contact-loss transient (eqs 9-12) against the paper's numbers, computed from the model."""

from __future__ import annotations

import numpy as np
import pytest

from airo_mission.backends.sim.contact_loss import ContactLossInputs, ContactLossModel, euler_n3
from airo_mission.backends.sim.rubber import (
    joint_angle_change_deg,
    restoration_m,
    rubber_deflection_m,
)
from airo_mission.backends.sim.transient import transient_report
from airo_mission.robot.params import RobotParams, apply_overrides


@pytest.fixture(scope="module")
def report() -> dict:
    return transient_report(RobotParams())


def test_n3_just_after_contact_loss(report: dict) -> None:
    assert report["n3_initial_N"] == pytest.approx(35.5, rel=0.05)


def test_n3_at_0_2_s(report: dict) -> None:
    assert report["n3_at_0_2s_N"] == pytest.approx(22.2, rel=0.10)


def test_n3_settles_near_21_newton(report: dict) -> None:
    assert report["n3_final_N"] == pytest.approx(21.0, rel=0.10)
    assert report["n3_settled_N"] == pytest.approx(report["n3_final_N"], abs=0.05)


def test_most_of_the_drop_happens_by_0_2_s(report: dict) -> None:
    share = (report["n3_initial_N"] - report["n3_at_0_2s_N"]) / (report["n3_initial_N"] - report["n3_final_N"])
    assert 0.85 < share < 0.97  # the paper: about 91 %


def test_joint_angle_change(report: dict) -> None:
    assert report["delta_theta3_deg"] == pytest.approx(0.59, rel=0.05)
    assert report["delta_psi2_deg"] == pytest.approx(1.48, rel=0.05)
    assert report["delta_psi2_deg"] > 0  # positive, as in the experiments


def test_static_eq_10_alone_is_lower() -> None:
    m = ContactLossModel(RobotParams())
    th = np.array(m.theta4_0_rad)
    static = float(m.n3_from_state(th, np.array(0.0), np.array(0.0), -1.0))
    assert static == pytest.approx(29.7, abs=0.3)
    assert m.n3_initial_n > static + 5.0  # link 4's inertial reaction


@pytest.mark.parametrize(
    ("name", "values"),
    [("spring_stiffness_nm_per_deg", [0.006, 0.0116, 0.02, 0.03]), ("spring_natural_angle_deg", [90.0, 112.0, 130.0, 150.0])],
)
def test_drop_in_the_first_0_2_s_grows(name: str, values: list[float]) -> None:
    drops = []
    for v in values:
        rep = transient_report(apply_overrides(RobotParams(), {name: v}), t_end_s=0.3)
        drops.append(rep["n3_initial_N"] - rep["n3_at_0_2s_N"])
    assert all(b > a for a, b in zip(drops, drops[1:], strict=False)), drops


def test_settles_near_the_same_value_whatever_the_spring() -> None:
    finals = [
        transient_report(apply_overrides(RobotParams(), {"spring_stiffness_nm_per_deg": k}), t_end_s=2.0)["n3_final_N"]
        for k in (0.006, 0.0116, 0.03)
    ]
    assert max(finals) - min(finals) < 1.0


def test_drop_smallest_near_horizontal() -> None:
    drops = {}
    for g in (-90.0, -45.0, 0.0, 45.0, 90.0):
        m = ContactLossModel(RobotParams(), ContactLossInputs(gamma_deg=g))
        drops[g] = m.n3_initial_n - float(m.n3(0.2))
    assert min(drops, key=drops.__getitem__) == 0.0


def test_closed_form_matches_euler_at_1e_4() -> None:
    m = ContactLossModel(RobotParams())
    for t in (0.05, 0.2, 0.6):
        assert float(m.n3(t)) == pytest.approx(euler_n3(m, t, 1e-4), abs=0.02)


def test_swinging_reading_matches_its_own_euler_and_lands_lower() -> None:
    m = ContactLossModel(RobotParams(), ContactLossInputs(reading="swinging"))
    assert float(m.n3(0.2)) == pytest.approx(euler_n3(m, 0.2, 1e-4), abs=0.05)
    assert m.n3_initial_n == pytest.approx(ContactLossModel(RobotParams()).n3_initial_n)
    assert m.n3_final_n < ContactLossModel(RobotParams()).n3_final_n - 1.0


def test_rubber_laws() -> None:
    r = RobotParams()
    assert rubber_deflection_m(50.0, r) == pytest.approx(0.002)
    assert restoration_m(35.5, 22.2, r) == pytest.approx(0.00034, rel=0.03)
    linear = apply_overrides(r, {"rubber_exponent": 1.0})
    assert restoration_m(35.5, 22.2, linear) == pytest.approx(0.00053, rel=0.02)
    # a preload on a stiffening rubber restores less for the same drop
    assert restoration_m(35.5, 22.2, r, preload_n=10.0) < restoration_m(35.5, 22.2, r)


def test_eq_12_readings() -> None:
    r = RobotParams()
    assert joint_angle_change_deg(0.00034, 0.00034, r) == pytest.approx(0.592, abs=0.005)
    assert joint_angle_change_deg(0.00034, 0.00034, r, "printed") == pytest.approx(0.197, abs=0.005)
