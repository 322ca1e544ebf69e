"""Straight-pipe posture from geometry (PHYSICS.md, 'Geometry of the straight-pipe posture')."""

from __future__ import annotations

import pytest

from airo_mission.errors import ConfigError
from airo_mission.robot.geometry import shaft_space_m, straight_posture, wheel_space_m
from airo_mission.robot.params import RobotParams, apply_overrides
from airo_mission.robot.sensing import tau3_nm, theta3_deg


def test_spaces_match_the_paper() -> None:
    r = RobotParams()
    assert wheel_space_m(r, 0.104) == pytest.approx(0.071, abs=5e-4)
    assert shaft_space_m(r) == pytest.approx(0.016, abs=1e-9)


def test_middle_joint_angle_in_a_straight_pipe() -> None:
    p = straight_posture(RobotParams(), -1.0)
    assert p.theta3_deg == pytest.approx(-18.41, abs=0.01)
    # equals -alpha + beta of the earlier trajectory (-40.29 + 21.88)
    assert p.theta3_deg == pytest.approx(-40.29 + 21.88, abs=0.01)
    assert p.phi3_deg == pytest.approx(80.79, abs=0.01)
    assert p.theta4_deg == pytest.approx(21.9, abs=0.1)
    assert 9.0 < p.theta4_deg < 85.0  # inside the passive joints' working range


def test_potentiometers_at_minus_one_newton_metre() -> None:
    r = RobotParams()
    p = straight_posture(r, -1.0)
    assert p.psi2_deg == pytest.approx(-46.03, abs=0.01)
    assert p.psi1_deg == pytest.approx(-34.46, abs=0.01)
    assert tau3_nm(p.psi1_deg, p.psi2_deg, r) == pytest.approx(-1.0, abs=1e-9)
    assert theta3_deg(p.psi2_deg, r) == pytest.approx(p.theta3_deg)


def test_posture_follows_the_geometry() -> None:
    wider = apply_overrides(RobotParams(), {"wheel_pair_width_m": 0.08})
    assert straight_posture(wider).theta3_deg < straight_posture(RobotParams()).theta3_deg


def test_impossible_geometry_is_a_config_error() -> None:
    with pytest.raises(ConfigError):
        straight_posture(apply_overrides(RobotParams(), {"wheel_pair_width_m": 0.2}))
    with pytest.raises(ConfigError):
        straight_posture(RobotParams(), pipe_diameter_m=0.5)
