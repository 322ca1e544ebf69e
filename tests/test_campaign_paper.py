"""The Table III comparison: Spearman with ties, and the per-course rows from a real campaign."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from scipy.stats import nbinom, spearmanr

from airo_mission.campaign.paper import (
    TABLE_III,
    baselines,
    compare_with_table_iii,
    constant_rates,
    nb_log_likelihood,
    nb_probability,
    predictive_p_values,
    smoothed_rate,
    spearman,
    table_iii_rate,
    two_rate_rates,
)
from airo_mission.campaign.paper import main as paper_main
from airo_mission.campaign.paper_runs import course_results, first_attempt_mode

MISSIONS = Path(__file__).resolve().parent.parent / "missions"


@pytest.mark.parametrize(
    ("x", "y"),
    [
        ([1, 2, 3, 4], [1, 3, 2, 4]),
        ([table_iii_rate(c) for c in TABLE_III], [0.9, 0.8, 0.85, 0.4, 0.7, 1.0, 1.0, 0.6, 0.95, 1.0]),
        ([0, 0, 1, 1, 1], [0.2, 0.1, 0.3, 0.3, 0.9]),
    ],
)
def test_spearman_matches_scipy_with_ties(x, y) -> None:
    assert spearman(x, y) == pytest.approx(spearmanr(x, y).statistic, abs=1e-12)


def test_spearman_constant_side_is_undefined() -> None:
    assert spearman([1, 1, 1], [1, 2, 3]) is None
    with pytest.raises(ValueError):
        spearman([1], [1])


def test_baselines_are_the_issues_figures() -> None:
    """Issue 28's figures, pure computation: constant −15.9, two-rate −11.0 in-sample, saturated −7.0.

    The issue also states −14.0 for the two-rate model leave-one-course-out;
    pooling the other courses of a course's group gives −13.60 (checked here
    term by term), which docs/validation.md reports instead.
    """
    b = baselines()
    assert round(b["constant"], 1) == -15.9
    assert round(b["two_rate_in_sample"], 1) == -11.0
    assert round(b["saturated"], 1) == -7.0
    # leave-one-course-out by hand: wall courses are certain from the others (15/15);
    # I (f=0) from 25/36, B/C/E (f=1) from 25/35, D (f=6) from 25/30, H (f=2) from 25/34
    def nb(f: int, p: float) -> float:
        return math.log(math.comb(f + 4, f)) + 5 * math.log(p) + f * math.log(1 - p)

    by_hand = nb(0, 25 / 36) + 3 * nb(1, 25 / 35) + nb(6, 25 / 30) + nb(2, 25 / 34)
    assert b["two_rate_leave_one_out"] == pytest.approx(by_hand, abs=1e-12)
    assert round(b["two_rate_leave_one_out"], 1) == -13.6
    assert constant_rates()["D"] == pytest.approx(50 / 61)
    assert two_rate_rates()["A"] == 1.0 and two_rate_rates()["D"] == pytest.approx(30 / 41)


def test_negative_binomial_is_a_distribution_and_matches_scipy() -> None:
    for p in (0.3, 50 / 61, 0.97):
        assert sum(nb_probability(k, p) for k in range(400)) == pytest.approx(1.0, abs=1e-9)
        for k in (0, 1, 6):
            assert nb_log_likelihood(k, p) == pytest.approx(nbinom.logpmf(k, 5, p), abs=1e-12)
    assert nb_log_likelihood(0, 1.0) == 0.0
    assert nb_log_likelihood(1, 1.0) == -math.inf
    with pytest.raises(ValueError):
        nb_log_likelihood(-1, 0.5)


def test_predictive_p_values_are_the_two_tails() -> None:
    pv = predictive_p_values(6, 0.9)
    assert pv["at_least"] == pytest.approx(nbinom.sf(5, 5, 0.9), rel=1e-9)
    assert pv["at_most"] == pytest.approx(nbinom.cdf(6, 5, 0.9), rel=1e-9)
    assert predictive_p_values(0, 0.5)["at_least"] == pytest.approx(1.0)


def test_smoothed_rate_is_never_certain() -> None:
    assert 0.0 < smoothed_rate(0, 200) < smoothed_rate(200, 200) < 1.0
    with pytest.raises(ValueError):
        smoothed_rate(0, 0)


def test_comparison_from_real_first_attempts() -> None:
    """Courses A and D run for real; each first attempt is classified from the simulator's ground truth."""
    files = [str(MISSIONS / "course-A.yaml"), str(MISSIONS / "course-D.yaml")]
    results = course_results(files, trials=12, seeds=[1])
    assert set(results) == {"A", "D"}
    for res in results.values():
        assert res["n"] == 12 and sum(res["modes"].values()) == 12
        assert res["modes"]["passed"] == res["passed"]
    assert results["D"]["passed"] < 12  # D fails some first attempts at the paper's settings
    assert results == course_results(files, trials=12, seeds=[1])  # seeded
    cmp = compare_with_table_iii(results)
    d = cmp["rows"][1]
    assert d["course"] == "D" and d["paper"] == "5/11" and d["paper_rate"] == pytest.approx(5 / 11)
    assert d["log_likelihood"] == pytest.approx(nb_log_likelihood(6, smoothed_rate(results["D"]["passed"], 12)))
    assert cmp["log_likelihood"] == pytest.approx(sum(r["log_likelihood"] for r in cmp["rows"]))
    assert cmp["baselines"] == baselines()


def test_first_attempt_mode_reads_the_ground_truth() -> None:
    summary = {"steps": [{"kind": "tbranch", "attempts": 2, "result": "completed"}]}
    events = [{"event": "detector_armed", "t_s": 1.0, "step": 1, "attempt": 1},
              {"event": "detector_armed", "t_s": 9.0, "step": 1, "attempt": 2}]
    late = {"traverses": [{"t_s": 3.0, "passed": False, "reason": "late"}, {"t_s": 10.0, "passed": True}]}
    assert first_attempt_mode(summary, events, late) == "late"
    missed = {"traverses": [{"t_s": 10.0, "passed": True}], "contact_losses": [{"t_s": 2.5}]}
    assert first_attempt_mode(summary, events, missed) == "sub_threshold"
    assert first_attempt_mode(summary, events, {"traverses": [{"t_s": 10.0, "passed": True}]}) == "other"
    ok = {"steps": [{"kind": "tbranch", "attempts": 1, "result": "completed"}]}
    assert first_attempt_mode(ok, events, {}) == "passed"


def test_paper_command_prints_the_likelihood_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cmp.json"
    assert paper_main([str(MISSIONS / "course-G.yaml"), "--trials", "3", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "| G | 5/5" in text and "two rates -10.96 in-sample, -13.60 leave-one-course-out" in text
    assert json.loads(out.read_text())["rows"][0]["course"] == "G"
    assert paper_main(["--trials", "0"]) == 2
