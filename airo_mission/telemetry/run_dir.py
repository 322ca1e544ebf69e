"""Where a run's files go: ``--out DIR`` names the directory itself, else ``runs/<name>-<UTC>``.

An existing non-empty directory is refused (a run never mixes its files with
another's); an existing empty one is used.
"""

from __future__ import annotations

import re
from datetime import UTC, datetime
from pathlib import Path

from airo_mission.errors import ConfigError

__all__ = ["make_run_dir", "default_run_dir", "MISSION_FILE", "TELEMETRY_FILE", "EVENTS_FILE", "SUMMARY_FILE"]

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


def make_run_dir(out: Path | None, mission_name: str, root: Path = Path("runs")) -> Path:
    """Create the run directory; ConfigError if ``out`` exists and is not an empty directory."""
    path = Path(out) if out is not None else default_run_dir(mission_name, root)
    if path.exists():
        if not path.is_dir():
            raise ConfigError(f"--out {path}: exists and is not a directory")
        if any(path.iterdir()):
            raise ConfigError(f"--out {path}: directory exists and is not empty; choose a new one")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create run directory {path}: {exc.strerror}") from None
    return path
