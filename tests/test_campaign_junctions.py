"""Per-junction campaign figures (issue 26 item 2): one row per T-branch step, causes of every failed attempt.

Course D nearly always completes (retries rescue it) yet about one first attempt in
three fails: the per-junction row must say why, and its counts must add up.
On a route with tees passed straight, the headline is the branch turn alone.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from airo_mission.campaign.trial import ATTEMPT_CAUSES
from airo_mission.cli import main

MISSIONS = Path(__file__).resolve().parent.parent / "missions"


def _campaign(capsys: pytest.CaptureFixture[str], mission: str, trials: int, *extra: str) -> str:
    code = main(["campaign", str(MISSIONS / mission), "--trials", str(trials), "--seed", "3", "--jobs", "1", *extra])
    out = capsys.readouterr()
    assert code == 0, out.err
    return out.out


def test_course_d_names_the_cause_of_every_failed_attempt(capsys: pytest.CaptureFixture[str]) -> None:
    m = json.loads(_campaign(capsys, "course-D.yaml", 30, "--json"))["missions"][0]
    (row,) = m["tbranch_steps"]
    first_ok = round(row["first_attempt_rate"] * row["trials"])
    # far more failed first attempts than failed missions, each with its cause, the counts adding up
    assert row["failed_first_attempts"] == row["trials"] - first_ok > 2 * sum(m["failures"].values())
    assert list(row["first_attempt_causes"]) == list(ATTEMPT_CAUSES)
    assert sum(row["first_attempt_causes"].values()) == row["failed_first_attempts"]
    # every failed attempt, retries included: attempts made minus the passes
    attempts = round(row["mean_attempts"] * row["trials"])
    assert row["failed_attempts"] == attempts - round(m["per_attempt_rate"] * attempts)
    assert sum(row["attempt_causes"].values()) == row["failed_attempts"]
    assert m["attempt_causes"] == row["attempt_causes"]  # one step: the mission's total is the row's
    # the causes are the simulator's judgement, not padding: each failed traverse is one failed attempt
    physical = sum(row["attempt_causes"][c] for c in ("late_trigger", "false_trigger", "traction", "tracking"))
    assert physical == m["traverse_failures"] > 0 and row["attempt_causes"]["other"] == 0
    assert row["exit"] == "branch" and row["chainage_m"] == 0.5 and row["passed_straight"] is False
    assert m["first_attempt_rate"] == row["first_attempt_rate"] and m["branch_turns"] == row["trials"]
    assert "missed" not in m  # one name per count: undetected_junctions (detector) vs missed_junction (cause)

    table = _campaign(capsys, "course-D.yaml", 30)
    (line,) = [x for x in table.splitlines() if x.startswith("    step 1 branch at 0.50 m")]
    causes = ", ".join(f"{c} {n}" for c, n in row["first_attempt_causes"].items() if n)
    assert f"failed first attempts {row['failed_first_attempts']} ({causes})" in line


def test_tees_passed_straight_are_apart_from_the_headline(capsys: pytest.CaptureFixture[str]) -> None:
    m = json.loads(_campaign(capsys, "long-main.yaml", 4, "--json"))["missions"][0]
    rows = m["tbranch_steps"]
    assert [(r["step_index"], r["exit"], r["passed_straight"]) for r in rows] == [
        (1, "main", True), (3, "main", True), (7, "branch", False)]
    assert all(isinstance(r["chainage_m"], float) for r in rows) and rows[0]["chainage_m"] < rows[2]["chainage_m"]
    assert [r["name"] for r in rows] == ["T1 service to No. 12", "T2 service to No. 24", "T3 branch to No. 40"]
    turn = rows[2]
    assert m["first_attempt_rate"] == turn["first_attempt_rate"] and m["branch_turns"] == turn["trials"] == 4
    assert m["passed_straight"]["n"] == rows[0]["trials"] + rows[1]["trials"] == 8
