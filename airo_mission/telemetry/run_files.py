"""Bounded readers of a run directory's JSON files, for the plot, the observations and the report."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from airo_mission.errors import ConfigError
from airo_mission.telemetry.run_dir import EVENTS_FILE

__all__ = ["read_json", "read_events", "MAX_EVENT_LINE"]

#: An event is a few hundred bytes; a line this long is not one.
MAX_EVENT_LINE = 1 << 20


def read_json(path: Path) -> Any:
    """A JSON file, or None when absent; ConfigError when unreadable or malformed."""
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read ({exc})") from None
    except (ValueError, RecursionError) as exc:
        raise ConfigError(f"{path}: not valid JSON ({str(exc)[:80]})") from None


def read_events(run_dir: Path) -> list[dict[str, Any]]:
    """The events of ``events.jsonl`` (a torn last line, as a crash leaves it, is dropped)."""
    path = run_dir / EVENTS_FILE
    if not path.exists():
        return []
    out: list[dict[str, Any]] = []
    try:
        with open(path, encoding="utf-8") as f:
            for n, line in enumerate(f, 1):
                if len(line) > MAX_EVENT_LINE:
                    raise ConfigError(f"{path}:{n}: line of {len(line)} characters is not an event")
                try:
                    e = json.loads(line)
                except (ValueError, RecursionError):
                    break  # a partial last line (or garbage from there on)
                if isinstance(e, dict):
                    out.append(e)
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read events ({exc})") from None
    return out
