"""Bounded readers of a run directory's JSON files, for the plot, the observations and the report.

``read_events`` is :func:`airo_mission.telemetry.record.read_run_events`'s list: the
one policy for a bad or torn line, and one run per file (mixed runs refused).
``read_summary`` is ``summary.json`` checked to be of the same run as the events.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from airo_mission.errors import ConfigError
from airo_mission.telemetry.record import MAX_EVENT_LINE, read_run_events
from airo_mission.telemetry.run_dir import SUMMARY_FILE
from airo_mission.telemetry.segments import check_same_run

__all__ = ["read_json", "read_events", "read_summary", "MAX_EVENT_LINE"]


def read_json(path: Path) -> Any:
    """A JSON file, or None when absent; ConfigError when unreadable or malformed."""
    if not path.exists():
        return None
    from airo_mission.bounded_io import read_capped

    try:
        return json.loads(read_capped(path).decode("utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read ({exc})") from None
    except (ValueError, RecursionError) as exc:
        raise ConfigError(f"{path}: not valid JSON ({str(exc)[:80]})") from None


def read_events(run_dir: Path) -> list[dict[str, Any]]:
    """The events of ``events.jsonl`` (a torn last line is dropped; any other bad line, or two runs, refused)."""
    log, _ = read_run_events(Path(run_dir))
    return log.events


def read_summary(run_dir: Path, run_id: str | None) -> dict[str, Any] | None:
    """``summary.json`` (None when absent); ConfigError when it is not a summary or names another run."""
    path = Path(run_dir) / SUMMARY_FILE
    doc = read_json(path)
    if doc is not None and not isinstance(doc, dict):
        raise ConfigError(f"{path}: not a summary document")
    check_same_run(doc, run_id, path)
    return doc
