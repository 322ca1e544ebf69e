"""Robot files and --robot/--set: checked like a mission file, and really simulated.

A robot file changes what the simulator is (spring, noise); these tests run
the real simulator and measure the change from the telemetry it records.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from airo_mission.cli import main
from airo_mission.errors import MissionFileError
from airo_mission.mission.loader import load_mission
from airo_mission.robot.files import load_robot_file, robot_file_text, robot_settings_from_text

ROOT = Path(__file__).resolve().parent.parent
COURSE_A = ROOT / "missions" / "course-A.yaml"

NOISE_MISSION = """\
version: 1
name: noise-check
robot: {robot}
pipe: courses/A
backend:
  sim: {{seed: 3}}
steps:
  - straight: {{distance_m: 0.4}}
"""

BAD_ROBOT = """\
version: 1
params:
  spring_stifness_nm_per_deg: 0.02
  rubber_exponent: 0.5
noise:
  psi2_sigma_deg: -1
"""


def _psi2_sigma(run_dir: Path) -> float:
    """σ of ψ2 in the steady part of a straight run: residuals around a straight line."""
    with open(run_dir / "telemetry.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if float(r["t_s"]) > 1.0]
    t = np.array([float(r["t_s"]) for r in rows])
    y = np.array([float(r["psi2_deg"]) for r in rows])
    resid = y - np.polyval(np.polyfit(t, y, 1), t)
    return float(np.std(resid, ddof=2))


def test_set_psi2_sigma_really_changes_the_simulated_noise(tmp_path: Path) -> None:
    mission = tmp_path / "m.yaml"
    mission.write_text(NOISE_MISSION.format(robot="airo-5.2"))
    assert main(["dry-run", str(mission), "--out", str(tmp_path / "default"), "--quiet"]) == 0
    assert main(["dry-run", str(mission), "--set", "psi2_sigma_deg=0.35", "--out", str(tmp_path / "noisy"),
                 "--quiet"]) == 0
    default, noisy = _psi2_sigma(tmp_path / "default"), _psi2_sigma(tmp_path / "noisy")
    assert default == pytest.approx(0.25, rel=0.15)
    assert noisy == pytest.approx(0.35, rel=0.15)
    # the recorded mission is the one written, not the simulated robot
    assert (tmp_path / "noisy" / "mission.yaml").read_text() == mission.read_text()


def test_bad_robot_file_gives_file_line_col_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    robot = tmp_path / "bad.yaml"
    robot.write_text(BAD_ROBOT)
    code = main(["dry-run", str(COURSE_A), "--robot", str(robot), "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert f"{robot}:3:3: params.spring_stifness_nm_per_deg: unknown field" in err
    assert "did you mean 'spring_stiffness_nm_per_deg'" in err
    assert f"{robot}:4:20: params.rubber_exponent:" in err
    assert f"{robot}:6:19: noise.psi2_sigma_deg:" in err
    assert not (tmp_path / "r").exists()


def test_invalid_combination_is_reported_at_params(tmp_path: Path) -> None:
    text = "version: 1\nparams:\n  middle_joint_min_deg: 10.0\n  middle_joint_max_deg: 5.0\n"
    with pytest.raises(MissionFileError) as exc:
        robot_settings_from_text(text, "r.yaml")
    assert exc.value.errors[0].path == "params" and "middle_joint_min_deg" in exc.value.errors[0].message


def test_a_mission_file_is_not_a_robot_file() -> None:
    with pytest.raises(MissionFileError, match="not a robot file"):
        robot_settings_from_text(COURSE_A.read_text(), "course-A.yaml")


def test_written_file_round_trips_with_small_numbers_and_comments(tmp_path: Path) -> None:
    text = robot_file_text("unit 3", {"link4_inertia_kg_m2": 1.2e-5, "spring_stiffness_nm_per_deg": 0.0128},
                           {"psi2_sigma_deg": 0.35}, {"psi2_sigma_deg": "95% 0.34 .. 0.36"}, header="a\nb")
    path = tmp_path / "unit3.yaml"
    path.write_text(text)
    settings = load_robot_file(path)
    assert settings.params == {"link4_inertia_kg_m2": 1.2e-5, "spring_stiffness_nm_per_deg": 0.0128}
    assert settings.noise == {"psi2_sigma_deg": 0.35} and settings.robot.name == "unit 3"


def test_set_unknown_name_suggests(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["dry-run", str(COURSE_A), "--set", "psi2_sigma=0.3"]) == 2
    assert "did you mean 'psi2_sigma_deg'" in capsys.readouterr().err


def test_mission_robot_file_is_resolved_and_confined(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "unit3.yaml").write_text("version: 1\nname: unit3\nparams:\n  spring_stiffness_nm_per_deg: 0.0128\n"
                                         "noise:\n  psi2_sigma_deg: 0.35\n  psi1_sigma_deg: 0.3\n")
    mission = tmp_path / "m.yaml"
    mission.write_text(NOISE_MISSION.format(robot="unit3.yaml").replace("sim: {seed: 3}",
                                                                        "sim: {seed: 3, noise: {psi1_sigma_deg: 0.2}}"))
    loaded = load_mission(mission)
    assert loaded.robot.spring_stiffness_nm_per_deg == 0.0128 and loaded.robot.name == "unit3"
    noise = loaded.mission.backend.options.noise
    assert noise.psi2_sigma_deg == 0.35 and noise.psi1_sigma_deg == 0.2  # the mission's own value wins
    assert main(["dry-run", str(mission), "--out", str(tmp_path / "r"), "--quiet"]) == 0
    assert _psi2_sigma(tmp_path / "r") == pytest.approx(0.35, rel=0.15)

    outside = tmp_path / "sub"
    outside.mkdir()
    (outside / "m.yaml").write_text(NOISE_MISSION.format(robot="../unit3.yaml"))
    assert main(["validate", str(outside / "m.yaml")]) == 2
    assert "robot file must be inside the mission's folder" in capsys.readouterr().out + capsys.readouterr().err


def test_campaign_takes_robot_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    robot = tmp_path / "stiff.yaml"
    robot.write_text("version: 1\nparams:\n  spring_stiffness_nm_per_deg: 0.03\n")
    assert main(["campaign", str(COURSE_A), "--trials", "2", "--jobs", "1", "--robot", str(robot), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc  # a campaign ran with the robot file; bad files fail before any trial:
    robot.write_text("version: 1\nparams:\n  spring_stiffness_nm_per_deg: -1.0\n")
    assert main(["campaign", str(COURSE_A), "--trials", "2", "--jobs", "1", "--robot", str(robot)]) == 2


def test_run_refuses_robot_without_emulate(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(COURSE_A), "--backend", "sim", "--set", "psi2_sigma_deg=0.3"]) == 2
    assert "--emulate" in capsys.readouterr().err
