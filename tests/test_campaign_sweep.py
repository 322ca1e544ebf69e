"""--sweep parsing and how a sweep point changes a mission."""

from __future__ import annotations

from pathlib import Path

import pytest

from airo_mission.campaign.sweep import apply_parameter, check_sweep, parse_sweep, sweep_names
from airo_mission.errors import ConfigError, UnknownNameError
from airo_mission.mission.loader import load_mission
from airo_mission.mission.model import TBranchStep

MISSION = """\
version: 1
name: sweep-test
pipe: courses/D
backend:
  sim: {seed: 7}
steps:
  - straight: {distance_m: 0.25}
  - tbranch:
      exit: branch
      detector: {moving_average: {threshold_deg: 1.0, min_samples: 10}}
      retry: {attempts: 4, adapt: {threshold_deg: [1.0, 0.9]}}
  - straight: {distance_m: 0.3}
"""


@pytest.fixture
def loaded(tmp_path: Path):
    path = tmp_path / "m.yaml"
    path.write_text(MISSION)
    return load_mission(path)


def test_parse_sweep_ok() -> None:
    s = parse_sweep("threshold_deg=0.8, 1.0,1.2")
    assert (s.name, s.kind, s.values) == ("threshold_deg", "detector", (0.8, 1.0, 1.2))
    assert parse_sweep("spring_stiffness_nm_per_deg=0.006,0.03").kind == "robot"
    assert parse_sweep("psi2_sigma_deg=0.1").kind == "noise"
    assert parse_sweep("omega_rad_s=1.2,1.6").kind == "trajectory"
    assert {"spring_natural_angle_deg", "threshold_deg", "psi2_sigma_deg"} <= set(sweep_names())


def test_unknown_name_suggests() -> None:
    with pytest.raises(UnknownNameError, match="did you mean 'threshold_deg'"):
        parse_sweep("treshold_deg=1,2")
    with pytest.raises(UnknownNameError, match="did you mean 'spring_stiffness_nm_per_deg'"):
        parse_sweep("spring_stifness_nm_per_deg=0.01")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("threshold_deg", "NAME=V1,V2"),
        ("=1,2", "NAME=V1,V2"),
        ("threshold_deg=", "comma-separated"),
        ("threshold_deg=1,,2", "comma-separated"),
        ("threshold_deg=1,abc", "'abc' is not a number"),
        ("threshold_deg=1,nan", "finite"),
        ("threshold_deg=1,1.0", "repeat"),
    ],
)
def test_parse_errors(text: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_sweep(text)


def _tbranch(loaded):
    return next(s.tbranch for s in loaded.mission.steps if isinstance(s, TBranchStep))


def test_apply_threshold_noise_robot_trajectory(loaded) -> None:
    th = apply_parameter(loaded, "threshold_deg", 0.8)
    assert _tbranch(th).detector == {"moving_average": {"threshold_deg": 0.8, "min_samples": 10}}
    assert _tbranch(th).retry.adapt.threshold_deg is None  # the swept value holds on every attempt
    assert _tbranch(loaded).detector["moving_average"]["threshold_deg"] == 1.0  # original untouched

    noisy = apply_parameter(loaded, "psi2_sigma_deg", 0.4)
    assert noisy.mission.backend.options.noise.psi2_sigma_deg == 0.4
    assert noisy.mission.backend.options.seed == 7

    stiff = apply_parameter(loaded, "spring_stiffness_nm_per_deg", 0.02)
    assert stiff.robot.spring_stiffness_nm_per_deg == 0.02
    assert stiff.mission.robot_overrides == {"spring_stiffness_nm_per_deg": 0.02}
    assert loaded.robot.spring_stiffness_nm_per_deg != 0.02

    slow = apply_parameter(loaded, "omega_rad_s", 1.2)
    assert _tbranch(slow).trajectory.omega_rad_s == 1.2


def test_check_sweep_rejects_values_the_models_reject(loaded) -> None:
    check_sweep([loaded], parse_sweep("threshold_deg=0.8,1.2"))
    with pytest.raises(ConfigError, match="spring_stiffness_nm_per_deg=-1"):
        check_sweep([loaded], parse_sweep("spring_stiffness_nm_per_deg=-1"))
    with pytest.raises(ConfigError, match="psi2_sigma_deg"):
        check_sweep([loaded], parse_sweep("psi2_sigma_deg=0.2,-0.1"))
