"""Rebuild ``summary.json`` from what a run directory holds (after a crash, or to check a record).

The runner's session writes ``summary.json`` at the end of a run from the
summary reducer (:mod:`airo_mission.engine.reducer`), a fold over the run's
events and rows; here the same fold (:func:`airo_mission.engine.view.fold`,
whose ``RunView`` is that reducer and the rest of what views show) reads them
back. A run killed with SIGKILL (or a host that lost power) leaves
``telemetry.csv`` (flushed every 20 rows, i.e. at most 1 s at risk) and
``events.jsonl`` (flushed on every event) behind; this module feeds them to
the same reducer, so a completed run's rebuilt summary equals its live one in
every field but the wall-clock ones, and a killed run is reported as
``interrupted`` with exit code 137 and ``rebuilt_after_crash: true``.

Values that only the live process knew (``wall_time_s``, ``overruns``) are
taken from an existing ``summary.json`` when one is there and readable. The
files are read by the one run reader (:mod:`airo_mission.telemetry.record`): a
partial last line in either file (a crash mid-write) is dropped and counted
(``dropped_lines``), any other bad line is refused with its file and line,
and so are two runs' events in one file.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from airo_mission.bounded_io import read_at_most
from airo_mission.engine.view import fold
from airo_mission.errors import ConfigError
from airo_mission.telemetry.record import read_run_events, read_telemetry
from airo_mission.telemetry.run_dir import MISSION_FILE, SUMMARY_FILE

__all__ = ["rebuild_summary", "write_rebuilt_summary", "RunFiles", "read_run_files", "MAX_RUN_FILE_BYTES",
           "PREVIOUS_SUMMARY_FILE", "WALL_CLOCK_FIELDS"]

#: Where ``summarize`` keeps a summary.json that differs from the rebuilt one (never destroyed).
PREVIOUS_SUMMARY_FILE = "summary.previous.json"
#: Fields only the live process can know; everything else a rebuild reproduces.
WALL_CLOCK_FIELDS = ("wall_time_s",)

MAX_RUN_FILE_BYTES = 512 << 20
"""A 50 ms run of 24 h is ~130 MB of telemetry; anything beyond 512 MiB is not a run file."""

#: markers a rebuilt summary has and a live one has not
REBUILD_MARKERS = ("rebuilt", "rebuilt_after_crash", "dropped_lines", "mission_copy_matches")


@dataclass
class RunFiles:
    """The readable content of one run directory."""

    run_dir: Path
    events: list[dict[str, Any]]
    t_s: list[float]
    odometry_m: list[float]
    step_kinds: list[str]
    mission_name: str
    mission_sha256: str | None
    previous: dict[str, Any] | None = None
    dropped_lines: int = 0
    notes: list[str] = field(default_factory=list)


def _read_capped(path: Path) -> bytes:
    try:
        with open(path, "rb") as fh:
            raw = read_at_most(fh, MAX_RUN_FILE_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if len(raw) > MAX_RUN_FILE_BYTES:
        raise ConfigError(f"{path}: larger than {MAX_RUN_FILE_BYTES >> 20} MiB, not a run file")
    return raw


def _mission_facts(path: Path) -> tuple[str, list[str], str | None]:
    """(name, step kinds, sha256) of the run's mission copy, read with the safe YAML loader."""
    if not path.is_file():
        return "", [], None
    from airo_mission.mission.safe_yaml import decode_text, parse_yaml  # the one safe YAML reader

    raw = _read_capped(path)
    digest = hashlib.sha256(raw).hexdigest()
    try:
        data = parse_yaml(decode_text(raw, str(path)), str(path)).data
    except Exception:  # noqa: BLE001 - a damaged copy only loses the names, not the rebuild
        return "", [], digest
    name = data.get("name") if isinstance(data.get("name"), str) else ""
    kinds: list[str] = []
    steps = data.get("steps")
    if isinstance(steps, list):
        for step in steps:
            if isinstance(step, dict) and len(step) == 1:
                kinds.append(str(next(iter(step))))
            else:
                kinds.append("?")
    return name, kinds, digest


def read_run_files(run_dir: Path) -> RunFiles:
    """Everything readable in ``run_dir``; ConfigError when it is not a run directory."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir}: not a directory")
    log, identity = read_run_events(run_dir)
    telemetry = read_telemetry(run_dir, columns=("t_s", "odometry_m"), log=log)  # the events' run, its segments
    events = log.events
    name, kinds, digest = _mission_facts(run_dir / MISSION_FILE)
    previous = None
    summary_path = run_dir / SUMMARY_FILE
    if summary_path.is_file():
        try:
            doc = json.loads(_read_capped(summary_path))
            previous = doc if isinstance(doc, dict) else None
            if previous is not None and previous.get("run_id") not in (None, identity.run_id):
                previous = None  # another run's summary: none of its values are this run's (it is set aside)
        except (ValueError, RecursionError):
            previous = None
    if not name:
        started = next((e for e in events if e["event"] == "run_started"), None)
        name = str(started.get("mission", "")) if started else ""
    t_s, odo = telemetry.columns["t_s"], telemetry.columns["odometry_m"]
    files = RunFiles(run_dir, events, list(t_s), list(odo), kinds, name or run_dir.name, digest, previous,
                     telemetry.dropped_lines + log.dropped_lines)
    return files


def rebuild_summary(run_dir: Path) -> dict[str, Any]:
    """The summary document of the run in ``run_dir``, folded from its events and telemetry rows."""
    files = read_run_files(run_dir)
    last = SimpleNamespace(t_s=files.t_s[-1], odometry_m=files.odometry_m[-1]) if files.t_s else None
    reducer = fold(files.events, last, rows=len(files.t_s))  # summary.json is the RunView of the records
    if not reducer.mission:
        reducer.mission = files.mission_name
    prev = files.previous or {}
    doc = reducer.summary(extra={"wall_time_s": prev.get("wall_time_s"), "overruns": prev.get("overruns")})
    doc["rebuilt"] = True
    doc["rebuilt_after_crash"] = not reducer.ended
    doc["dropped_lines"] = files.dropped_lines
    if reducer.mission_sha256 is not None and files.mission_sha256 is not None:
        doc["mission_copy_matches"] = reducer.mission_sha256 == files.mission_sha256
    return doc


def write_rebuilt_summary(run_dir: Path) -> dict[str, Any]:
    """Rebuild and write ``summary.json`` atomically; a different one already there is kept beside it.

    The earlier file goes to ``summary.previous.json`` (never overwritten by
    a worse record), unless it equals the rebuilt one apart from the
    rebuild markers.
    """
    doc = rebuild_summary(run_dir)
    path = Path(run_dir) / SUMMARY_FILE
    tmp = path.with_suffix(".json.tmp")
    try:
        if path.is_file():
            old = json.loads(_read_capped(path)) if path.stat().st_size else None
            same = isinstance(old, dict) and {k: v for k, v in old.items() if k not in REBUILD_MARKERS} == {
                k: v for k, v in doc.items() if k not in REBUILD_MARKERS
            }
            if not same:
                os.replace(path, path.with_name(PREVIOUS_SUMMARY_FILE))
        tmp.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n", encoding="utf-8")
        tmp.replace(path)
    except (ValueError, RecursionError):
        os.replace(path, path.with_name(PREVIOUS_SUMMARY_FILE))
        tmp.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n", encoding="utf-8")
        tmp.replace(path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise ConfigError(f"cannot write {exc.filename or path}: {exc.strerror or exc}") from None
    return doc
