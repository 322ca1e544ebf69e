"""Robot parameter overrides by name, as missions and --set use them."""

from __future__ import annotations

import math

import pytest

from airo_mission.errors import ConfigError, UnknownNameError
from airo_mission.robot.params import apply_overrides, parse_set_options, robot_profile


def test_default_profile_is_the_paper_robot() -> None:
    p = robot_profile("airo-5.2")
    assert p.spring_stiffness_nm_per_deg == 0.0116
    assert p.spring_natural_angle_deg == 112.0
    assert math.isclose(p.spring_stiffness_nm_per_rad, 0.0116 * 180 / math.pi)


def test_override_replaces_and_revalidates() -> None:
    p = apply_overrides(robot_profile("airo-5.2"), {"spring_stiffness_nm_per_deg": 0.02})
    assert p.spring_stiffness_nm_per_deg == 0.02
    with pytest.raises(ConfigError, match="greater than 0"):
        apply_overrides(p, {"spring_stiffness_nm_per_deg": -1.0})


def test_unknown_override_suggests() -> None:
    with pytest.raises(UnknownNameError, match="spring_stiffness_nm_per_deg"):
        apply_overrides(robot_profile("airo-5.2"), {"spring_stifness_nm_per_deg": 0.02})
    with pytest.raises(UnknownNameError, match="did you mean 'airo-5.2'"):
        robot_profile("airo-52")


@pytest.mark.parametrize("bad", ["K", "=1", "K=abc", "K=nan", "K=inf"])
def test_set_option_errors(bad: str) -> None:
    with pytest.raises(ConfigError):
        parse_set_options([bad])


def test_set_options_parse() -> None:
    assert parse_set_options(["a=1", " b = 2.5"]) == {"a": 1.0, "b": 2.5}
