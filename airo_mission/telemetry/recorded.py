"""A recorded run read back as typed rows and events: for ``export-log --format mcap`` and ``view``.

Read by the one run reader (:mod:`airo_mission.telemetry.record`): capped to
memory, a torn last line (a crash mid-write) dropped, any other malformed
line a one-line ConfigError naming the file and line, mixed runs refused.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from airo_mission.errors import ConfigError
from airo_mission.telemetry.record import EventLog, read_run_events, read_telemetry
from airo_mission.telemetry.rows import ROW_FIELDS, TelemetryRow
from airo_mission.telemetry.run_dir import MISSION_FILE

__all__ = ["read_rows", "read_run", "export_mcap"]


def read_rows(run_dir: Path, log: EventLog | None = None) -> list[TelemetryRow]:
    """The rows of ``telemetry.csv`` (ConfigError when it is missing, too big, malformed or of another version).

    ``log``: the run's events, already read (the rows are checked against them: one run, its segments).
    """
    t = read_telemetry(Path(run_dir), log=log)
    if any(c not in t.columns for c in ROW_FIELDS):
        raise ConfigError(f"{t.path}: written by an earlier airo-mission (columns {', '.join(t.header)}); "
                          f"this command needs all of {', '.join(ROW_FIELDS)}")
    return [TelemetryRow(*values) for values in zip(*(t.columns[c] for c in ROW_FIELDS), strict=True)]


def read_run(run_dir: Path) -> tuple[str, list[TelemetryRow], list[dict[str, Any]]]:
    """(mission name, rows, events) of a run directory."""
    run_dir = Path(run_dir)
    log, _ = read_run_events(run_dir)
    rows = read_rows(run_dir, log)
    events = log.events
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
