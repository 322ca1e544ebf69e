"""The run printout says why each failed attempt failed and that a run was resumed (issue 16)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from airo_mission.cli import main

ROOT = Path(__file__).resolve().parent.parent
COURSE_D = ROOT / "missions" / "course-D.yaml"
SURVEY = ROOT / "missions" / "survey.yaml"


def test_each_failed_attempt_is_listed_with_its_reason(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert main(["dry-run", str(COURSE_D), "--seed", "5", "--out", str(out)]) == 0  # a seed that retries
    text = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    retries = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    retries = [e for e in retries if e["event"] == "retry"]
    tbranch = next(s for s in summary["steps"] if s["kind"] == "tbranch")
    assert tbranch["attempts"] > 1, "course-D's seed 5 needs retries; pick another seed if that changed"
    listed = [line.strip() for line in text.splitlines() if line.startswith("    attempt ")]
    assert len(listed) == len(retries) == tbranch["attempts"] - 1
    for line, retry in zip(listed, retries, strict=True):
        assert line == f"attempt {retry['failed_attempt']} failed: {retry['reason']}"


def test_a_resumed_run_says_it_was_resumed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from test_run_lock import _StopAfterStep

    from airo_mission.engine.session import execute
    from airo_mission.mission.loader import load_mission

    run_dir = tmp_path / "run"
    execute(load_mission(SURVEY), out_dir=run_dir, stop=_StopAfterStep(run_dir, 3))
    assert main(["run", str(SURVEY), "--resume", str(run_dir)]) == 0
    text = capsys.readouterr().out
    assert "  resumed from checkpoint " in text and " at step 3, attempt 1 " in text


def test_a_tight_turn_is_noted_and_a_comfortable_one_is_not(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A dry-run's passed turn that started within 3 ticks of its late limit says so (docs/can-protocol.md).

    Which bug makes this fail: a note that never comes (course D's turns pass by ~1 mm), one that comes
    for a wall-in-front route's comfortable turn (A: ~20 mm), or one for the swept model, which has no
    turn-start limit.
    """
    assert main(["dry-run", str(COURSE_D), "--seed", "2", "--quiet", "--out", str(tmp_path / "d")]) == 0
    notes = [line for line in capsys.readouterr().out.splitlines() if line.startswith("  note: ")]
    assert len(notes) == 1 and "inside its late limit (52.0 mm past the edge)" in notes[0]
    course_a = ROOT / "missions" / "course-A.yaml"
    assert main(["dry-run", str(course_a), "--quiet", "--out", str(tmp_path / "a")]) == 0
    assert "note: " not in capsys.readouterr().out
    assert main(["dry-run", str(COURSE_D), "--seed", "2", "--quiet", "--out", str(tmp_path / "s"),
                 "--set", "swept_turn_model=1"]) == 0
    assert "note: " not in capsys.readouterr().out


def test_tight_turns_counts_ticks_of_travel() -> None:
    from airo_mission.commands.dry_run import tight_turns

    def truth(turn_m: float, passed: bool = True) -> dict:
        return {"traverses": [{"tee_index": 3, "passed": passed, "late_limit_m": 0.052,
                               "turn_distance_past_loss_m": turn_m, "speed_mps": 0.05}]}

    (note,) = tight_turns(truth(0.0495))
    assert "segment 3 started 2.5 mm (1.0 ticks at 0.050 m/s)" in note
    assert tight_turns(truth(0.040)) == []  # 12 mm: 4.8 ticks
    assert tight_turns(truth(0.0495, passed=False)) == []  # a failed turn is in the attempt lines already
    assert tight_turns(None) == [] and tight_turns({"traverses": [{"passed": True}]}) == []  # CAN, old records
