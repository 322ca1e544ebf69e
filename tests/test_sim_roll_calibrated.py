"""The calibrated profile airo-5.2-table3 (issue 28 item 2): one fitted parameter, roll misalignment.

Which bug makes this fail: the roll acting on a route where a wall guides the
head or on a vertical entry, the derived profile drawing a roll at all, the
profile's fitted value drifting from what the fit of the checked-in derived
campaign gives, or the fit's leave-one-course-out figure being computed in-sample.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import pytest

from airo_mission.campaign.paper import main as paper_main
from airo_mission.campaign.paper import profile_values
from airo_mission.campaign.paper_fit import fit_report, miss_for_sigma, results_from, sigma_for_miss
from airo_mission.campaign.paper_runs import apply_unknowns
from airo_mission.engine.session import execute
from airo_mission.mission.loader import load_mission
from airo_mission.robot.params import PROFILES, TABLE3_ROLL_SIGMA_DEG

ROOT = Path(__file__).resolve().parent.parent


def _reasons(course: str, sigma: float, seeds: range) -> Counter[str]:
    loaded = apply_unknowns(load_mission(ROOT / "missions" / f"course-{course}.yaml"),
                            {"roll_misalignment_sigma_deg": sigma})
    out: Counter[str] = Counter()
    for seed in seeds:
        gt = execute(loaded, backend_name="sim", seed=seed, record=False).ground_truth or {}
        out.update(str(t["reason"]) for t in gt["traverses"])
    return out


def test_roll_fails_only_unguided_non_vertical_entries() -> None:
    wide = 45.0  # q = P(|δ| > 20°) = 0.66
    assert _reasons("B", wide, range(12))["roll"] >= 4
    for course in ("A", "H"):  # a wall in front (A); a vertical entry leg (H)
        assert _reasons(course, wide, range(6))["roll"] == 0


def test_the_derived_profile_never_rolls() -> None:
    assert PROFILES["airo-5.2"].roll_misalignment_sigma_deg == 0.0
    assert _reasons("B", 0.0, range(6))["roll"] == 0


def test_miss_probability_inverts() -> None:
    assert miss_for_sigma(10.0) == pytest.approx(0.0455, abs=1e-4)  # 2σ
    assert sigma_for_miss(miss_for_sigma(13.1)) == pytest.approx(13.1, rel=1e-6)
    assert sigma_for_miss(0.0) == 0.0


def test_the_profile_holds_the_fit_of_the_checked_in_derived_campaign() -> None:
    doc = json.loads((ROOT / "docs" / "validation" / "centre.json").read_text(encoding="utf-8"))
    report = fit_report(results_from(doc))
    assert report["fitted"]["roll_misalignment_sigma_deg"] == pytest.approx(TABLE3_ROLL_SIGMA_DEG, abs=0.05)
    assert PROFILES["airo-5.2-table3"].roll_misalignment_sigma_deg == TABLE3_ROLL_SIGMA_DEG
    assert profile_values("airo-5.2-table3") == {"roll_misalignment_sigma_deg": TABLE3_ROLL_SIGMA_DEG}
    # out of sample is worse than in sample, and both beat the two-rate leave-one-out baseline (-13.60)
    assert report["log_likelihood_in_sample"] > report["log_likelihood_leave_one_out"] > -13.6
    assert report["leave_one_out"]["E"]["q"] != report["fitted"]["miss_probability"]


def test_unknown_profile_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert paper_main(["--robot", "airo-5.3", "--trials", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "airo-5.2" in err and len(err.strip().splitlines()) == 1
