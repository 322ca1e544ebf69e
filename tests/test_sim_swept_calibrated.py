"""The swept calibrated profile airo-5.2-swept-table3 (issue 28 item 2): two fitted parameters.

Which bug makes this fail: the rubber's unloading share not reaching the
simulated Δψ2 step (D would not fail sub-threshold), the profile's fitted
values drifting from what the fit of the checked-in grid of campaigns gives,
the grid fit picking anything but the likelihood's maximum, or its
leave-one-course-out figure being computed in-sample.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import pytest

from airo_mission.backends.sim.step_model import predicted_step_deg
from airo_mission.campaign.paper import profile_values
from airo_mission.campaign.paper_fit import fit_grid_report
from airo_mission.campaign.paper_runs import apply_unknowns, first_attempt_mode
from airo_mission.engine.session import execute
from airo_mission.mission.loader import load_mission
from airo_mission.mission.pipe import PipeTee
from airo_mission.robot.params import (
    PROFILES,
    SWEPT_TABLE3_ROLL_SIGMA_DEG,
    SWEPT_TABLE3_UNLOADING_SHARE,
)

ROOT = Path(__file__).resolve().parent.parent


def test_the_unloading_share_scales_the_step() -> None:
    loaded = load_mission(ROOT / "missions" / "course-D.yaml")
    pipe = loaded.pipe
    assert pipe is not None
    tee = next(i for i, f in pipe.features if isinstance(f, PipeTee))
    full = predicted_step_deg(pipe, tee, PROFILES["airo-5.2-swept"])
    half = predicted_step_deg(pipe, tee, PROFILES["airo-5.2-swept"].model_copy(update={"rubber_unloading_share": 0.5}))
    assert half == pytest.approx(full / 2, rel=0.02)  # eq. (12) is nearly linear in the spring-back
    assert 1.3 < full < 1.5  # the paper's partial model on D: 1.48°


def _modes(share: float, seeds: range) -> Counter[str]:
    loaded = apply_unknowns(load_mission(ROOT / "missions" / "course-D.yaml"),
                            {"swept_turn_model": 1.0, "rubber_unloading_share": share})
    out: Counter[str] = Counter()
    for seed in seeds:
        res = execute(loaded, backend_name="sim", seed=seed, record=False)
        out[first_attempt_mode(res.summary, res.events, res.ground_truth or {})] += 1
    return out


def test_d_fails_sub_threshold_with_a_hysteretic_rubber_and_never_late_in_time() -> None:
    assert _modes(1.0, range(6))["sub_threshold"] == 0
    assert _modes(0.3, range(6))["sub_threshold"] >= 3  # campaign: 0.17 passed at 0.3, mostly sub-threshold


def test_the_grid_fit_takes_the_maximum_and_leaves_courses_out() -> None:
    def grid(d_passed: int) -> dict[str, dict[str, int]]:
        res = {c: {"passed": 600, "n": 600} for c in "ACFGIJ"}
        res.update({"B": {"passed": 500, "n": 600}, "C": {"passed": 500, "n": 600}, "E": {"passed": 500, "n": 600},
                    "H": {"passed": 430, "n": 600}, "D": {"passed": d_passed, "n": 600}})
        return res
    report = fit_grid_report("x", {0.4: grid(150), 0.5: grid(272), 0.6: grid(450)})
    assert report["fitted"]["x"] == 0.5  # D at 5/11 of Table III
    # left out, D is predicted by the others, which do not move: the tie keeps the largest value
    assert report["leave_one_out"]["D"]["x"] == 0.6
    assert report["log_likelihood_in_sample"] > report["log_likelihood_leave_one_out"]


def test_the_profile_holds_the_fit_of_the_checked_in_grid() -> None:
    doc = json.loads((ROOT / "docs" / "validation" / "swept-fit.json").read_text(encoding="utf-8"))
    report = fit_grid_report("rubber_unloading_share", {float(v): r for v, r in doc["results"].items()})
    assert report["fitted"]["rubber_unloading_share"] == SWEPT_TABLE3_UNLOADING_SHARE
    assert report["fitted"]["roll_misalignment_sigma_deg"] == pytest.approx(SWEPT_TABLE3_ROLL_SIGMA_DEG, abs=0.05)
    assert report["log_likelihood_leave_one_out"] == pytest.approx(doc["log_likelihood_leave_one_out"], abs=1e-9)
    assert report["log_likelihood_in_sample"] > report["log_likelihood_leave_one_out"] > -13.6
    assert profile_values("airo-5.2-swept-table3") == {
        "swept_turn_model": 1.0, "rubber_unloading_share": SWEPT_TABLE3_UNLOADING_SHARE,
        "roll_misalignment_sigma_deg": SWEPT_TABLE3_ROLL_SIGMA_DEG,
    }
