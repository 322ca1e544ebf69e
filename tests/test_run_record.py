"""What a run directory records for an inspection record: start/end, job, robot, observations at the end."""

from __future__ import annotations

import csv
import json
from datetime import datetime
from pathlib import Path

from airo_mission.cli import main
from airo_mission.engine.reducer import SummaryReducer
from airo_mission.telemetry.rebuild import rebuild_summary

ROOT = Path(__file__).resolve().parent.parent


def test_a_dry_run_records_when_who_and_what_robot_and_writes_its_observations(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert main(["dry-run", str(ROOT / "missions" / "inspection-route.yaml"), "--out", str(out),
                 "--operator", "J. Smith", "--json"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    start = datetime.fromisoformat(summary["started_utc"].replace("Z", "+00:00"))
    end = datetime.fromisoformat(summary["ended_utc"].replace("Z", "+00:00"))
    assert start <= end and summary["software_version"]
    assert summary["job"]["operator"] == "J. Smith" and summary["robot"]["profile"] == "airo-5.2"
    assert len(summary["mission_sha256"]) == 64
    # the observations table is written at the end of the run, from its events
    events = [json.loads(x) for x in (out / "events.jsonl").read_text().splitlines()]
    stops = [(e["label"], round(e["distance_m"], 2)) for e in events if e["event"] == "inspection_started"]
    with open(out / "observations.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["kind"] == "inspection"]
    assert [(r["label"], round(float(r["distance_m"]), 2)) for r in rows] == stops and len(stops) >= 2
    # summarize reproduces them (the job and robot come from the events, not from the live process)
    rebuilt = rebuild_summary(out)
    assert rebuilt["job"] == summary["job"] and rebuilt["started_utc"] == summary["started_utc"]


def test_the_reducer_takes_job_and_robot_from_run_started() -> None:
    r = SummaryReducer()
    r.event({"event": "run_started", "mission": "m", "steps": [], "t_s": 0.0, "job": {"site": "A-street"},
             "robot": {"profile": "airo-5.2", "protocol": "AIRo-5.2 host protocol 1"}})
    doc = r.summary()
    assert doc["job"] == {"site": "A-street"} and doc["robot"]["protocol"] == "AIRo-5.2 host protocol 1"
