"""Where a run's files go: ``--out DIR`` names the directory itself, else ``runs/<name>-<UTC>``.

Claiming one (atomically, locked for the run) is :mod:`airo_mission.telemetry.run_lock`'s job.
"""

from __future__ import annotations

import re
from datetime import UTC, datetime
from pathlib import Path

__all__ = ["default_run_dir", "MISSION_FILE", "TELEMETRY_FILE", "EVENTS_FILE", "SUMMARY_FILE"]

MISSION_FILE = "mission.yaml"
TELEMETRY_FILE = "telemetry.csv"
EVENTS_FILE = "events.jsonl"
SUMMARY_FILE = "summary.json"


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "-", name).strip("-") or "mission"


def default_run_dir(mission_name: str, root: Path = Path("runs"), now: datetime | None = None) -> Path:
    """``root/<mission-name>-<UTC timestamp>``, with a counter if that exists already."""
    stamp = (now or datetime.now(UTC)).strftime("%Y%m%dT%H%M%SZ")
    base = root / f"{_slug(mission_name)}-{stamp}"
    path, n = base, 1
    while path.exists():
        n += 1
        path = base.with_name(f"{base.name}-{n}")
    return path
