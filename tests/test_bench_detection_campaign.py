"""bench/bench_detection_campaign.py: the detector campaign's command line and JSON (tiny runs)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
import bench_detection_campaign as bench  # noqa: E402


def test_courses_restrict_the_missions_and_the_detector_replaces_every_tbranch(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert bench.main(["--trials", "2", "--jobs", "1", "--courses", "DH", "--detector", "sea_torque:threshold_sigma=4.0"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["trials"] == 2
    (row,) = doc["detectors"]
    assert row["detector"] == "sea_torque:threshold_sigma=4.0"
    assert sorted(row["courses"]) == ["D", "H"]
    for course in row["courses"].values():
        lo, hi = course["first_attempt_ci"]
        assert 0.0 <= lo <= course["first_attempt_rate"] <= hi <= 1.0
    missions = bench.missions_with("sea_torque:threshold_sigma=4.0", "D")
    assert len(missions) == 1
    detectors = [s.tbranch.detector for s in missions[0].mission.steps if hasattr(s, "tbranch")]
    assert detectors == [{"sea_torque": {"threshold_sigma": 4.0}}]


def test_bad_course_letters_are_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        bench.main(["--courses", "DZ"])
    assert exc.value.code == 2
    assert "letters A-J only" in capsys.readouterr().err
