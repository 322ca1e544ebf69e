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
