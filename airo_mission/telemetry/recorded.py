"""A recorded run read back as typed rows and events: for ``export-log --format mcap`` and ``view``.

Read by the one run reader (:mod:`airo_mission.telemetry.record`): capped to
memory, a torn last line (a crash mid-write) dropped, any other malformed
line a one-line ConfigError naming the file and line, mixed runs refused.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from airo_mission.errors import ConfigError
from airo_mission.telemetry.record import read_telemetry
from airo_mission.telemetry.rows import COLUMNS, TelemetryRow
from airo_mission.telemetry.run_dir import MISSION_FILE
from airo_mission.telemetry.run_files import read_events

__all__ = ["read_rows", "read_run", "export_mcap"]


def read_rows(run_dir: Path) -> list[TelemetryRow]:
    """The rows of ``telemetry.csv`` (ConfigError when it is missing, too big, malformed or of another version)."""
    t = read_telemetry(Path(run_dir))
    if t.header != COLUMNS:
        raise ConfigError(f"{t.path}: written by an earlier airo-mission (columns {', '.join(t.header)}); "
                          f"this command needs all of {', '.join(COLUMNS)}")
    return [TelemetryRow(*values) for values in zip(*(t.columns[c] for c in COLUMNS), strict=True)]


def read_run(run_dir: Path) -> tuple[str, list[TelemetryRow], list[dict[str, Any]]]:
    """(mission name, rows, events) of a run directory."""
    run_dir = Path(run_dir)
    rows = read_rows(run_dir)
    events = read_events(run_dir)
    mission = next((str(e.get("mission")) for e in events if e.get("event") == "run_started"), "")
    if not mission and (run_dir / MISSION_FILE).is_file():
        mission = run_dir.name
    return mission, rows, events


def export_mcap(run_dir: Path, output: Path) -> int:
    """Write the run's rows and events as MCAP to ``output`` (atomically); the number of messages."""
    from airo_mission.telemetry.mcap_log import write_mcap

    mission, rows, events = read_run(run_dir)
    try:
        return write_mcap(Path(output), rows, events, mission=mission)
    except OSError as exc:
        raise ConfigError(f"cannot write {output}: {exc.strerror or exc}") from None
