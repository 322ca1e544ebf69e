"""One event stream, one reducer: the live summary and ``summarize``'s rebuilt one are the same fold.

For completed, aborted, faulted and resumed runs of several missions and
seeds, ``summarize`` on the run directory reproduces ``summary.json`` in every
field but the wall-clock one. Every event of those runs matches its schema
(``engine/events.py``), and a damaged events file cannot make the fold
allocate without bound.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from airo_mission.engine.events import EVENT_FIELDS, FAILURE_FIELDS, check_event, events_json_schema
from airo_mission.engine.reducer import SummaryReducer
from airo_mission.engine.session import execute
from airo_mission.engine.signals import StopRequest
from airo_mission.errors import ConfigError
from airo_mission.exit_codes import ExitCode
from airo_mission.mission.loader import load_mission
from airo_mission.telemetry.rebuild import (
    PREVIOUS_SUMMARY_FILE,
    rebuild_summary,
    write_rebuilt_summary,
)
from tests.mission_templates import COURSE_D

ROOT = Path(__file__).resolve().parent.parent
MISSIONS = ROOT / "missions"
#: live-only fields (the rebuild takes them from the summary it finds) and the rebuild's own markers
IGNORED = {"wall_time_s", "rebuilt", "rebuilt_after_crash", "dropped_lines", "mission_copy_matches"}


def _diff(live: dict[str, Any], rebuilt: dict[str, Any]) -> list[str]:
    keys = (set(live) | set(rebuilt)) - IGNORED
    return [f"{k}: live {live.get(k)!r} != rebuilt {rebuilt.get(k)!r}" for k in sorted(keys) if live.get(k) != rebuilt.get(k)]


def _course_d(tmp_path: Path, *, threshold: float = 1.0, attempts: int = 5, sim: str = "{seed: 3}") -> Path:
    path = tmp_path / "d.yaml"
    path.write_text(COURSE_D.format(name="d", sim=sim, on_abort="stop", threshold=threshold, attempts=attempts))
    return path


CASES = [
    ("course-A.yaml", 1), ("course-A.yaml", 7), ("course-D.yaml", 2), ("course-D.yaml", 11),
    ("course-H.yaml", 4), ("inspection-route.yaml", 3), ("survey.yaml", 5),
]


@pytest.mark.parametrize(("mission", "seed"), CASES)
def test_summarize_reproduces_the_live_summary(tmp_path: Path, mission: str, seed: int) -> None:
    out = tmp_path / "run"
    result = execute(load_mission(MISSIONS / mission), backend_name="sim", seed=seed, out_dir=out)
    live = json.loads((out / "summary.json").read_text())
    assert live == result.summary
    rebuilt = rebuild_summary(out)
    assert _diff(live, rebuilt) == []
    assert rebuilt["rebuilt"] is True and rebuilt["rebuilt_after_crash"] is False
    assert live["ticks"] == len((out / "telemetry.csv").read_text().splitlines()) - 1


def test_an_aborted_run_with_retries_is_rebuilt_exactly(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = execute(load_mission(_course_d(tmp_path, threshold=5.0, attempts=3)), out_dir=out)
    assert result.summary["result"] == "aborted" and result.exit_code == ExitCode.FAILED
    step = result.summary["steps"][1]
    assert step["attempts"] == 3 and step["reason"].startswith("retries exhausted after 3 attempt(s)")
    assert _diff(result.summary, rebuild_summary(out)) == []


def test_a_faulted_run_is_rebuilt_exactly(tmp_path: Path) -> None:
    out = tmp_path / "run"
    sim = "{seed: 4, faults: [{kind: nan, at_s: 6}]}"
    result = execute(load_mission(_course_d(tmp_path, sim=sim)), out_dir=out)
    assert result.summary["result"] == "faulted" and result.exit_code == ExitCode.FAULT
    assert result.summary["steps"][1]["result"] == "faulted"
    assert _diff(result.summary, rebuild_summary(out)) == []


def test_a_resumed_run_is_rebuilt_exactly(tmp_path: Path) -> None:
    out = tmp_path / "run"
    mission = load_mission(MISSIONS / "survey.yaml")
    stop = StopRequest()

    class StopAtInspection:
        def event(self, record: dict[str, Any]) -> None:
            if record["event"] == "inspection_started":
                stop.request(15)

    first = execute(mission, out_dir=out, stop=stop, observers=[StopAtInspection()])
    assert first.summary["result"] == "interrupted"
    second = execute(mission, resume=out)
    assert second.summary["result"] == "completed" and len(second.summary["resumes"]) == 1
    live = json.loads((out / "summary.json").read_text())
    assert _diff(live, rebuild_summary(out)) == []


def test_a_killed_run_is_reported_interrupted_with_137(tmp_path: Path) -> None:
    out = tmp_path / "run"
    execute(load_mission(MISSIONS / "course-A.yaml"), out_dir=out)
    events = (out / "events.jsonl").read_text().splitlines()
    # as SIGKILL leaves it: no run_ended, and the last telemetry rows after the last event
    (out / "events.jsonl").write_text("\n".join(e for e in events[:-6]) + "\n")
    (out / "summary.json").unlink()
    doc = rebuild_summary(out)
    assert doc["result"] == "interrupted" and doc["exit_code"] == ExitCode.KILLED
    assert doc["rebuilt_after_crash"] is True
    # the distance is the last telemetry row's, not the last event's
    last_row = (out / "telemetry.csv").read_text().splitlines()[-1].split(",")
    assert doc["distance_m"] == float(last_row[12])


def test_summarize_keeps_a_different_record_beside_the_rebuilt_one(tmp_path: Path) -> None:
    out = tmp_path / "run"
    execute(load_mission(MISSIONS / "course-A.yaml"), out_dir=out)
    good = (out / "summary.json").read_text()
    write_rebuilt_summary(out)  # same content: nothing set aside
    assert not (out / PREVIOUS_SUMMARY_FILE).exists()
    lines = (out / "events.jsonl").read_text().splitlines()
    (out / "events.jsonl").write_text("\n".join(lines[: len(lines) // 2]) + "\n")  # events lost
    doc = write_rebuilt_summary(out)
    assert doc["result"] == "interrupted"
    kept = json.loads((out / PREVIOUS_SUMMARY_FILE).read_text())
    assert {k: v for k, v in kept.items() if k not in IGNORED} == {  # the better record is kept
        k: v for k, v in json.loads(good).items() if k not in IGNORED
    }
    assert kept["result"] == "completed"


def test_huge_step_indices_and_deep_nesting_do_not_break_the_fold(tmp_path: Path) -> None:
    """A huge step index is ignored; a line that is not an event (deep nesting, a 5000-digit number) is
    refused with its file and line (the one reader's policy, telemetry/record.py), never a traceback."""
    out = tmp_path / "run"
    execute(load_mission(MISSIONS / "course-A.yaml"), out_dir=out)
    with open(out / "events.jsonl", "a") as f:
        f.write(json.dumps({"event": "step_entered", "step": 999_999_999, "t_s": 1.0, "attempt": 1}) + "\n")
    assert len(rebuild_summary(out)["steps"]) == 3
    n = len((out / "events.jsonl").read_text().splitlines())
    for bad in ('{"event": "detection", "step": 1, "x": ' + "[" * 100_000 + "]" * 100_000 + "}\n",
                '{"event": "step_ended", "step": 1, "n": ' + "9" * 5000 + "}\n"):
        keep = (out / "events.jsonl").read_text()
        (out / "events.jsonl").write_text(keep + bad + '{"event": "x", "t_s": 99.0}\n')
        with pytest.raises(ConfigError, match=rf"events.jsonl:{n + 1}: not an event"):
            rebuild_summary(out)
        (out / "events.jsonl").write_text(keep)


def test_the_reducer_ignores_steps_outside_the_mission() -> None:
    r = SummaryReducer()
    r.event({"event": "run_started", "mission": "m", "steps": ["straight"], "t_s": 0.0})
    for i in (-1, 1, 10**9, True, "0"):
        r.event({"event": "step_entered", "step": i, "attempt": 1, "started_s": 0.0, "t_s": 0.1})
    assert [s.result for s in r.steps] == ["not_reached"]


# ------------------------------------------------------------------ the event schema


@pytest.mark.parametrize(("mission", "seed"), CASES[:4])
def test_every_event_of_a_run_matches_its_schema(tmp_path: Path, mission: str, seed: int) -> None:
    result = execute(load_mission(MISSIONS / mission), backend_name="sim", seed=seed, out_dir=tmp_path / "r")
    failures = frozenset({"missed_junction", "approach_stalled", "traverse_stalled", "tracking_error",
                          "joint_overload", "attempt_timeout", "settle_stalled", "stalled"})
    names = {e["event"] for e in result.events}
    for e in result.events:
        assert check_event(e, failure_names=failures) == [], e
    # the run's life is in the stream
    for name in ("run_started", "mission_started", "step_entered", "step_ended", "attempt_started",
                 "attempt_ended", "phase_entered", "transition", "checkpoint", "run_ended"):
        assert name in names


def test_check_event_reports_a_missing_or_mistyped_field() -> None:
    good = {"event": "retry", "t_s": 1.0, "distance_m": 0.5, "step": 1, "failed_attempt": 1, "next_attempt": 2,
            "backoff_m": 0.25, "reason": "missed"}
    assert check_event(good) == []
    assert check_event({k: v for k, v in good.items() if k != "backoff_m"}) == ["retry: missing 'backoff_m'"]
    assert check_event({**good, "step": "1"})[0].startswith("retry: 'step'")
    assert check_event({**good, "step": True})[0].startswith("retry: 'step'")  # a bool is not an index
    # failure events are checked when their names are given
    bad = {"event": "missed_junction", "t_s": 1.0, "distance_m": 0.5, "state": "step1_approach"}
    assert check_event(bad) == []
    assert check_event(bad, failure_names=frozenset({"missed_junction"}))


def test_the_json_schema_lists_every_event() -> None:
    schema = events_json_schema()
    consts = [v["if"]["properties"]["event"]["const"] for v in schema["allOf"]]
    assert consts == list(EVENT_FIELDS)
    retry = next(v for v in schema["allOf"] if v["if"]["properties"]["event"]["const"] == "retry")
    assert "backoff_m" in retry["then"]["required"]
    assert set(FAILURE_FIELDS) == {"state", "reason", "step", "attempt"}
