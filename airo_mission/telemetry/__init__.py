"""Run directories: telemetry.csv, events.jsonl, summary.json and the mission copy; plots."""

from airo_mission.telemetry.recorder import COLUMNS, Recorder
from airo_mission.telemetry.run_dir import default_run_dir

__all__ = ["Recorder", "COLUMNS", "default_run_dir"]
