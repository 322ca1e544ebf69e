"""The T-branch ``timeout_s`` default follows from the speed (issue 16), checked on the real simulator."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from airo_mission.mission.loader import load_mission_text
from airo_mission.mission.model import TBranchParams, step_params
from airo_mission.mission.timing import default_timeout_s, needed_s, traverse_s

REPO = Path(__file__).resolve().parent.parent
COURSE_D = (REPO / "missions" / "course-D.yaml").read_text(encoding="utf-8")


def _slow_course_d(extra: str = "") -> str:
    """Course D (the paper's settings) at a quarter of the speed: 0.0125 m/s."""
    text = COURSE_D.replace("speed_mps: 0.05", "speed_mps: 0.0125")
    assert text != COURSE_D
    return text.replace("      exit: branch\n", "      exit: branch\n" + extra)


def _timeouts(text: str) -> list[float]:
    m = load_mission_text(text, "m.yaml").mission
    return [p.timeout_s for p in map(step_params, m.steps) if isinstance(p, TBranchParams)]


def test_the_default_follows_from_the_speed() -> None:
    assert _timeouts(COURSE_D) == [10.0]  # the paper's 10 s at 0.05 m/s
    # 1.5 x (2 pi / 1.6 + 0.1 / 0.0125) = 17.9 -> 18 s
    assert _timeouts(_slow_course_d()) == [18.0]


def test_the_step_speed_and_the_slowest_adapted_omega_count() -> None:
    text = (
        "version: 1\nname: t\ncontrol: {speed_mps: 0.05}\nsteps:\n"
        "  - tbranch: {exit: branch, speed_mps: 0.01}\n"
        "  - tbranch: {exit: branch, retry: {attempts: 3, adapt: {omega_rad_s: [1.6, 0.4]}}}\n"
        "  - tbranch: {exit: branch, speed_mps: 0.01, timeout_s: 7}\n"
    )
    first, second, third = _timeouts(text)
    assert first == pytest.approx(default_timeout_s(traverse_s(1.6, 1.0), 0.1, 0.01)) == 21.0
    assert second == 27.0  # 1.5 x (2 pi / 0.4 + 0.1 / 0.05) = 26.6
    assert third == 7.0  # what the file says is kept (and warned about)
    assert isinstance(first, float)


def test_the_formula() -> None:
    assert needed_s(4.0, 0.1, 0.05) == pytest.approx(6.0)
    assert default_timeout_s(4.0, 0.1, 0.05) == 10.0
    assert default_timeout_s(4.0, 0.1, 0.00001) == 3600.0  # the schema's bound


def _dry_run(tmp_path: Path, text: str, name: str) -> tuple[int, dict]:
    mission = tmp_path / f"{name}.yaml"
    mission.write_text(text.replace("# yaml-language-server: $schema=../schema/mission.schema.json\n", ""))
    proc = subprocess.run(
        [sys.executable, "-m", "airo_mission.cli", "dry-run", str(mission), "--json",
         "--out", str(tmp_path / f"run-{name}")],
        capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL,
    )
    assert "Traceback" not in proc.stderr
    return proc.returncode, json.loads(proc.stdout)


def test_a_slow_mission_completes_with_the_default(tmp_path: Path) -> None:
    code, summary = _dry_run(tmp_path, _slow_course_d(), "slow")
    assert code == 0 and summary["result"] == "completed", summary
    # The old fixed default, written out, aborts the same run: this is what the default fixes.
    code, summary = _dry_run(tmp_path, _slow_course_d("      timeout_s: 10\n"), "fixed")
    assert code == 1 and summary["result"] == "aborted"


def test_validate_warns_about_the_fixed_timeout_and_exits_0(tmp_path: Path) -> None:
    mission = tmp_path / "m.yaml"
    mission.write_text(_slow_course_d("      timeout_s: 10\n"))
    proc = subprocess.run(
        [sys.executable, "-m", "airo_mission.cli", "validate", str(mission)],
        capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 0 and proc.stdout == ""
    assert f"{mission}:17:18: steps.1.tbranch.timeout_s: warning: timeout_s 10 s cannot be met" in proc.stderr
    # the back-off (0.25 m < search_m 0.5 m) is not warned about: course D is mapped, retries are anchored
    assert proc.stderr.rstrip().endswith(f"{mission}: ok (1 warning)")
    doc = json.loads(subprocess.run(
        [sys.executable, "-m", "airo_mission.cli", "validate", "--json", str(mission)],
        capture_output=True, text=True, timeout=60,
    ).stdout)
    (entry,) = doc["files"]
    assert entry["valid"] is True and entry["errors"] == []
    assert sorted(w["path"] for w in entry["warnings"]) == ["steps.1.tbranch.timeout_s"]
