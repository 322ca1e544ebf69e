"""The Table III comparison: Spearman with ties, and the per-course rows from a real campaign."""

from __future__ import annotations

from pathlib import Path

import pytest
from scipy.stats import spearmanr

from airo_mission.campaign import InlineExecutor, run_campaign
from airo_mission.campaign.paper import TABLE_III, compare_with_table_iii, spearman, table_iii_rate
from airo_mission.mission.loader import load_mission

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


def test_comparison_rows_from_a_real_campaign() -> None:
    missions = [load_mission(MISSIONS / f"course-{c}.yaml") for c in ("A", "D", "H")]
    doc = run_campaign(missions, trials=3, seed=1, executor=InlineExecutor())
    cmp = compare_with_table_iii(doc)
    assert [r["course"] for r in cmp["rows"]] == ["A", "D", "H"]
    d = cmp["rows"][1]
    assert d["paper"] == "5/11" and d["paper_rate"] == pytest.approx(5 / 11)
    assert d["sim_first_attempt_rate"] == doc["missions"][1]["first_attempt_rate"]
    assert isinstance(cmp["d_among_two_lowest"], bool)
