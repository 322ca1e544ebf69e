"""Route-aware limits (issue 26 items 1 and 3): the mission timeout follows the route; a search window
smaller than the odometry tolerance at its tee is a warning with the value to write."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from airo_mission.engine.session import execute
from airo_mission.errors import MissionFileError
from airo_mission.mission.loader import load_mission, load_mission_text
from airo_mission.mission.timing import MISSION_TIMEOUT_FLOOR_S

REPO = Path(__file__).resolve().parent.parent
SURVEY_100 = "version: 1\nname: survey-100\n{safety}steps:\n  - straight: {{distance_m: 100}}\n"


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "airo_mission.cli", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def test_a_100_m_survey_at_the_default_speed_gets_a_timeout_it_can_finish_in_and_completes() -> None:
    loaded = load_mission_text(SURVEY_100.format(safety=""), "survey.yaml")
    assert loaded.mission.planned_s() == pytest.approx(2000.0)  # 100 m at 0.05 m/s
    assert loaded.mission.safety.mission_timeout_s == 3000.0  # 1.5 x, no longer the fixed 1800 s
    result = execute(loaded, record=False)
    assert result.summary["result"] == "completed", result.summary["reason"]
    assert result.summary["sim_time_s"] > 1800.0  # the old default would have cut it here


def test_a_short_route_keeps_the_1800_s_default() -> None:
    loaded = load_mission(REPO / "missions" / "course-D.yaml")
    assert loaded.mission.safety.mission_timeout_s == MISSION_TIMEOUT_FLOOR_S


def test_a_written_timeout_shorter_than_the_route_is_refused_with_the_fix(tmp_path: Path) -> None:
    path = tmp_path / "survey.yaml"
    path.write_text(SURVEY_100.format(safety="safety: {mission_timeout_s: 1800}\n"), encoding="utf-8")
    proc = _cli("validate", str(path), cwd=tmp_path)
    assert proc.returncode == 2
    line = proc.stdout.strip()
    assert line.startswith(f"{path}:3:29: safety.mission_timeout_s: mission_timeout_s 1800 s is shorter than "
                           "the route's planned time of 2000 s")
    assert "write at least 3000" in line
    # the fix it names validates
    path.write_text(SURVEY_100.format(safety="safety: {mission_timeout_s: 3000}\n"), encoding="utf-8")
    assert _cli("validate", str(path), cwd=tmp_path).returncode == 0


def test_the_timeout_error_is_not_reported_while_a_step_is_invalid() -> None:
    text = "version: 1\nname: x\nsafety: {mission_timeout_s: 1}\nsteps:\n  - straight: {distance_m: -1}\n"
    with pytest.raises(MissionFileError) as exc:
        load_mission_text(text, "m.yaml")
    assert [e.path for e in exc.value.errors] == ["steps.0.straight.distance_m"]


LONG_PIPE = """version: 1
name: long-main
inner_diameter_m: 0.105
segments:
  - straight: {length_m: 39.5}
  - tee: {entry: main, exit: branch}
  - straight: {length_m: 2.0}
"""


def _long_route(tmp_path: Path, search: str) -> Path:
    (tmp_path / "pipe.yaml").write_text(LONG_PIPE, encoding="utf-8")
    path = tmp_path / "m.yaml"
    path.write_text("version: 1\nname: long\npipe: pipe.yaml\nsteps:\n  - straight: {distance_m: 39.2}\n"
                    f"  - tbranch:\n      exit: branch\n{search}  - straight: {{distance_m: 0.5}}\n",
                    encoding="utf-8")
    return path


def test_a_search_window_smaller_than_the_odometry_tolerance_at_its_tee_is_a_warning_with_the_value(
    tmp_path: Path,
) -> None:
    proc = _cli("validate", str(_long_route(tmp_path, "      search_m: 0.5\n")), cwd=tmp_path)
    assert proc.returncode == 0  # a warning: the engine widens its window itself
    warning = proc.stderr.splitlines()[0]  # warnings go with the "ok" lines, to stderr
    assert warning.startswith(f"{tmp_path / 'm.yaml'}:8:17: steps.1.tbranch.search_m: warning: search_m 0.5 m "
                              "is smaller than the odometry tolerance at segment 1")
    assert "(0.81 m at 39.50 m of chainage: 2 cm + 2 %)" in warning
    assert warning.endswith("write search_m: 0.85")
    # the value it names gives no warning; nor does a window left to its default (the engine's to size)
    for search in ("      search_m: 0.85\n", ""):
        proc = _cli("validate", str(_long_route(tmp_path, search)), cwd=tmp_path)
        assert proc.returncode == 0 and "warning" not in proc.stdout + proc.stderr, proc.stdout
