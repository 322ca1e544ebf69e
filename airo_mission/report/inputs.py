"""Reading a run directory for the report: mission, pipe, job data, summary, events, telemetry.

Everything the report shows comes from the run directory alone, so that the
same directory always gives the same report. The pipe network is the run's
``pipe.yaml`` (``run``/``dry-run`` write it), else a built-in course named by
the mission, else the one given with ``--pipe``; job data is the mission's
``job:`` block with ``job.json`` (``--operator``) and the summary's ``job``
on top. Bad files give a ConfigError (one line), never a traceback.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from airo_mission.errors import AiroMissionError, ConfigError
from airo_mission.mission.model import Mission
from airo_mission.mission.pipe import PipeNetwork
from airo_mission.telemetry.observations import Observation, observation_rows, save_observations
from airo_mission.telemetry.record import EventLog, read_run_events
from airo_mission.telemetry.run_dir import EVENTS_FILE, MISSION_FILE, SUMMARY_FILE, TELEMETRY_FILE
from airo_mission.telemetry.run_files import read_events, read_json, read_summary

__all__ = ["RunData", "load_run", "write_observations", "read_json", "read_events", "JOB_FILE", "PIPE_FILE", "JOB_FIELDS"]

JOB_FILE = "job.json"
PIPE_FILE = "pipe.yaml"
JOB_FIELDS = ("site", "pipe_id", "client", "operator", "notes")


@dataclass
class RunData:
    """One run directory, read."""

    run_dir: Path
    mission_name: str
    mission: Mission | None
    pipe: PipeNetwork | None
    pipe_source: str
    summary: dict[str, Any]
    job: dict[str, str]
    events: list[dict[str, Any]]
    telemetry: dict[str, list[Any]]
    observations: list[Observation] = field(default_factory=list)


def _mission(run_dir: Path) -> Mission | None:
    path = run_dir / MISSION_FILE
    if not path.exists():
        return None
    from airo_mission.mission.safe_yaml import parse_yaml

    try:
        text = path.read_text(encoding="utf-8")
        return Mission.model_validate(parse_yaml(text, str(path)).data)
    except (OSError, UnicodeDecodeError, AiroMissionError, ValueError):
        return None  # the report says what it could not read; the events still tell the run


def _pipe(run_dir: Path, mission: Mission | None, given: PipeNetwork | None) -> tuple[PipeNetwork | None, str]:
    from airo_mission.mission.loader import load_pipe

    if given is not None:
        return given, "given with --pipe"
    if (run_dir / PIPE_FILE).exists():
        try:
            return load_pipe(PIPE_FILE, run_dir), f"{PIPE_FILE} of the run"
        except AiroMissionError as exc:
            raise ConfigError(f"{run_dir / PIPE_FILE}: invalid pipe file ({str(exc)[:120]})") from None
    ref = mission.pipe if mission is not None else None
    if ref and ref.startswith("courses/"):
        try:
            return load_pipe(ref), f"built-in {ref}"
        except AiroMissionError:
            pass
    if ref:
        return None, f"'{ref}' is not in the run directory (give it with --pipe FILE)"
    return None, "the mission names no pipe network"


def _job(run_dir: Path, mission: Mission | None, summary: dict[str, Any]) -> dict[str, str]:
    job = {k: "" for k in JOB_FIELDS}
    if mission is not None and mission.job is not None:
        job.update({k: str(getattr(mission.job, k) or "") for k in JOB_FIELDS})
    for extra in (read_json(run_dir / JOB_FILE), summary.get("job"), {"operator": summary.get("operator")}):
        if isinstance(extra, dict):
            job.update({k: str(v) for k, v in extra.items() if k in JOB_FIELDS and v})
    return job


def _telemetry(run_dir: Path, log: EventLog) -> dict[str, list[Any]]:
    """The telemetry columns, checked against the run's events (``log``: its run id and segments)."""
    from airo_mission.telemetry.plot import read_telemetry

    if not (run_dir / TELEMETRY_FILE).exists():
        return {}
    return read_telemetry(run_dir, log)


def _track(cols: dict[str, list[Any]]) -> list[tuple[float, float]]:
    t, d = cols.get("t_s") or [], cols.get("odometry_m") or []
    return [(a, b) for a, b in zip(t, d, strict=False) if math.isfinite(a) and math.isfinite(b)]


def load_run(run_dir: Path, pipe: PipeNetwork | None = None) -> RunData:
    """Read ``run_dir``; ConfigError when it is not a run directory or a file is unreadable."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir}: not a run directory")
    if not any((run_dir / f).exists() for f in (EVENTS_FILE, SUMMARY_FILE, TELEMETRY_FILE)):
        raise ConfigError(f"{run_dir}: no events.jsonl, summary.json or telemetry.csv: not a run directory")
    log, identity = read_run_events(run_dir)
    events = log.events
    summary = read_summary(run_dir, identity.run_id) or {}  # another run's summary: refused
    mission = _mission(run_dir)
    net, source = _pipe(run_dir, mission, pipe)
    cols = _telemetry(run_dir, log)
    name = str(summary.get("mission") or (mission.name if mission is not None else run_dir.name))
    run = RunData(run_dir, name, mission, net, source, summary, _job(run_dir, mission, summary), events, cols)
    run.observations = observation_rows(mission, events, net, _track(cols))
    return run


def write_observations(run_dir: Path, pipe: PipeNetwork | None = None) -> list[Observation]:
    """Build the table of ``run_dir`` from its files and write both forms (each atomically).

    ``pipe`` overrides the pipe network the run directory gives (its ``pipe.yaml``,
    else the built-in course its mission names). ConfigError when the run
    directory cannot be read or written.
    """
    run = load_run(Path(run_dir), pipe=pipe)
    save_observations(run_dir, run.mission_name, run.observations)
    return run.observations
