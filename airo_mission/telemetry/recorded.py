"""A recorded run read back as typed rows and events: for ``export-log --format mcap`` and ``view``.

Bounded like the other run-directory readers: ``telemetry.csv`` over
:data:`MAX_TELEMETRY_BYTES` is refused before reading, a torn last line (a
crash mid-write) is dropped, any other malformed line is a one-line
ConfigError naming the file and line.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from airo_mission.errors import ConfigError
from airo_mission.telemetry.rows import COLUMNS, TelemetryRow
from airo_mission.telemetry.run_dir import MISSION_FILE, TELEMETRY_FILE
from airo_mission.telemetry.run_files import read_events

__all__ = ["read_rows", "read_run", "export_mcap", "MAX_TELEMETRY_BYTES"]

#: ~10 days of 50 ms rows at ~115 bytes each
MAX_TELEMETRY_BYTES = 2 << 30
_STRINGS = {COLUMNS.index("state"), COLUMNS.index("mode")}


def _value(i: int, text: str) -> Any:
    return text if i in _STRINGS else float(text)


def read_rows(run_dir: Path) -> list[TelemetryRow]:
    """The rows of ``telemetry.csv`` (ConfigError when it is missing, too big or malformed)."""
    path = Path(run_dir) / TELEMETRY_FILE
    if not path.is_file():
        raise ConfigError(f"{run_dir}: not a run directory (no {TELEMETRY_FILE})")
    size = path.stat().st_size
    if size > MAX_TELEMETRY_BYTES:
        raise ConfigError(f"{path}: {size} bytes is over the {MAX_TELEMETRY_BYTES} a run's telemetry may have")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read ({exc})") from None
    lines = text.split("\n")
    if lines and lines[-1] != "":
        lines.pop()  # a torn last line
    header = lines[0].split(",") if lines else []
    if tuple(header) != COLUMNS:
        raise ConfigError(f"{path}:1: header is not the telemetry columns ({','.join(COLUMNS)[:60]}...)")
    rows = []
    for n, line in enumerate(lines[1:], 2):
        if not line:
            continue
        parts = line.split(",")
        try:
            if len(parts) != len(COLUMNS):
                raise ValueError(f"{len(parts)} fields, expected {len(COLUMNS)}")
            rows.append(TelemetryRow(*(_value(i, p) for i, p in enumerate(parts))))
        except ValueError as exc:
            raise ConfigError(f"{path}:{n}: not a telemetry row ({exc})") from None
    return rows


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
