"""Every example mission dry-runs to completion on the real simulator; course D needs retries sometimes."""

from __future__ import annotations

from pathlib import Path

import pytest

from airo_mission.engine.session import execute
from airo_mission.mission.loader import load_mission

MISSIONS = Path(__file__).resolve().parent.parent / "missions"
MISSION_FILES = sorted(MISSIONS.glob("*.yaml"))


@pytest.mark.parametrize("path", MISSION_FILES, ids=[p.stem for p in MISSION_FILES])
def test_every_mission_dry_runs_to_completed(path: Path) -> None:
    result = execute(load_mission(path), backend_name="sim", record=False)
    s = result.summary
    assert s["result"] == "completed", s["reason"]
    assert result.exit_code == 0
    assert all(step["result"] == "completed" for step in s["steps"])
    passed_straight = {e["step"] for e in result.events
                       if e["event"] == "phase_ended" and e["trigger"] == "junction_detected"
                       and e["reason"].startswith("passed the tee along the main line")}
    for step in s["steps"]:
        if step["kind"] == "tbranch":
            assert 1 <= step["attempts"] <= 100
            if step["index"] in passed_straight:  # a tee passed straight has no contact loss to detect
                assert step["detections"] == []
                continue
            assert step["detections"], "a completed tbranch was triggered by a detection"
            last = step["detections"][-1]
            assert last["delta_psi2_deg"] > 1.0 - 1e-9 or last["delta_psi2_deg"] > 0
    # telemetry kept in memory: header + one row per tick
    assert len(result.telemetry_lines) == s["ticks"] + 1


def test_course_d_needs_a_second_attempt_sometimes() -> None:
    loaded = load_mission(MISSIONS / "course-D.yaml")
    attempts = []
    results = []
    for seed in range(12):
        r = execute(loaded, backend_name="sim", seed=seed, record=False)
        tb = next(s for s in r.summary["steps"] if s["kind"] == "tbranch")
        attempts.append(tb["attempts"])
        results.append(r.summary["result"])
    assert max(attempts) >= 2, f"attempts per seed: {attempts}"
    assert results.count("completed") >= len(results) // 2, results
