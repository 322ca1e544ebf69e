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
        # the first detector is its own baseline: every trial agrees with itself
        assert course["paired_vs_first_detector"] == {"pairs": 2, "first_only": 0, "this_only": 0, "p_two_sided": 1.0}
    missions = bench.missions_with("sea_torque:threshold_sigma=4.0", "D")
    assert len(missions) == 1
    detectors = [s.tbranch.detector for s in missions[0].mission.steps if hasattr(s, "tbranch")]
    assert detectors == [{"sea_torque": {"threshold_sigma": 4.0}}]


def test_bad_course_letters_are_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        bench.main(["--courses", "DZ"])
    assert exc.value.code == 2
    assert "letters A-J only" in capsys.readouterr().err


def test_mcnemar_counts_only_the_discordant_pairs() -> None:
    base = {(0, k): k < 6 for k in range(10)}  # trials 0-5 passed
    new = {(0, k): k < 6 or k == 9 for k in range(10)}  # and trial 9 too
    assert bench.mcnemar(base, new, 0) == {"pairs": 10, "first_only": 0, "this_only": 1, "p_two_sided": 1.0}
    worse = {(0, k): k in (7, 8) for k in range(10)}  # lost 0-5, won 7 and 8
    got = bench.mcnemar(base, worse, 0)
    assert (got["first_only"], got["this_only"]) == (6, 2)
    assert got["p_two_sided"] == pytest.approx(2 * (1 + 8 + 28) / 256)  # exact binomial, n = 8
    assert bench.mcnemar(base, new, 1)["pairs"] == 0
