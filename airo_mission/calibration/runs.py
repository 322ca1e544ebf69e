"""A recorded run directory read for calibration: telemetry as arrays, its events, its mission and pipe.

``calibrate`` and ``compare`` need the same few things from a run: the
telemetry columns as numbers (one row per 50 ms tick), the events, and the
mission with its pipe (to know the tee the head lost contact at). Anything
they cannot use is a :class:`~airo_mission.errors.ConfigError` naming the
directory and what is missing: ``calibrate`` and ``compare`` exit 2 on it.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from airo_mission.errors import ConfigError, MissionFileError
from airo_mission.mission.chainage import tee_spans
from airo_mission.mission.loader import LoadedMission, load_mission, load_mission_text
from airo_mission.mission.pipe import PipeNetwork, PipeTee
from airo_mission.telemetry.record import EventLog, read_run_events, read_telemetry
from airo_mission.telemetry.run_dir import MISSION_FILE

__all__ = ["RunRecord", "read_run", "read_runs", "tee_chainages_m", "telemetry_arrays", "NUMERIC_COLUMNS"]
NUMERIC_COLUMNS = ("t_s", "psi1_deg", "psi2_deg", "theta3_deg", "tau3_nm", "tau3d_nm", "odometry_m", "speed_mps")
"""Telemetry columns calibration reads (the recorder writes more)."""
MAX_ROWS = 2_000_000
"""About 28 h of 50 ms ticks: a longer file is not a run."""
MIN_ROWS = 20


@dataclass
class RunRecord:
    """One run directory's telemetry as arrays, its events, and its mission (None if it cannot be loaded)."""

    path: Path
    columns: dict[str, NDArray[np.float64]]
    mode: NDArray[np.str_]
    state: NDArray[np.str_]
    events: list[dict[str, Any]] = field(default_factory=list)
    loaded: LoadedMission | None = None
    mission_error: str = ""
    #: who the run is (telemetry/record.py ``RunIdentity.key``): equal for a copy of the same run
    key: str = ""
    #: the run's ``run_id`` (None: a legacy record)
    run_id: str | None = None

    @property
    def t_s(self) -> NDArray[np.float64]:
        return self.columns["t_s"]

    def __len__(self) -> int:
        return int(self.t_s.shape[0])


def _read_telemetry(path: Path, log: EventLog | None = None,
                    ) -> tuple[dict[str, NDArray[np.float64]], NDArray[np.str_], NDArray[np.str_], str | None]:
    """The run's telemetry by the one run reader: capped, a torn last line dropped, NaN/inf refused by column,
    rows of another run than the events' (``log``) refused; and the rows' run id (None: the previous format)."""
    t = read_telemetry(path, columns=(*NUMERIC_COLUMNS, "mode", "state"), log=log)
    missing = [c for c in (*NUMERIC_COLUMNS, "mode", "state") if c not in t.columns]
    if missing:
        raise ConfigError(f"{t.path}: not the recorder's telemetry (missing columns: {', '.join(missing)})")
    if len(t) > MAX_ROWS:
        raise ConfigError(f"{t.path}: more than {MAX_ROWS} rows: not one run")
    if len(t) < MIN_ROWS:
        raise ConfigError(f"{t.path}: {len(t)} telemetry rows, too short a run to calibrate from or compare")
    t.require_finite(NUMERIC_COLUMNS)
    cols = {c: np.frombuffer(t.columns[c], dtype=np.float64).copy() for c in NUMERIC_COLUMNS}
    return cols, np.asarray(t.columns["mode"]), np.asarray(t.columns["state"]), t.run_id


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


def telemetry_arrays(lines: Iterable[str], file: str) -> tuple[dict[str, NDArray[np.float64]], NDArray[np.str_], NDArray[np.str_]]:
    """The numeric columns, modes and states of telemetry CSV ``lines`` (``file`` names it in errors)."""
    try:
        reader = csv.DictReader(lines)
        header = reader.fieldnames or []
        missing = [c for c in (*NUMERIC_COLUMNS, "mode", "state") if c not in header]
        if missing:
            raise ConfigError(f"{file}: not the recorder's telemetry (missing columns: {', '.join(missing)})")
        values: dict[str, list[float]] = {c: [] for c in NUMERIC_COLUMNS}
        modes: list[str] = []
        states: list[str] = []
        for n, row in enumerate(reader):
            if n >= MAX_ROWS:
                raise ConfigError(f"{file}: more than {MAX_ROWS} rows: not one run")
            if None in row or any(row.get(c) is None for c in NUMERIC_COLUMNS):
                continue  # a torn last line after a crash
            for c in NUMERIC_COLUMNS:
                values[c].append(_float(row[c]))
            modes.append(row["mode"])
            states.append(row["state"])
    except csv.Error as exc:
        raise ConfigError(f"{file}: cannot read ({exc})") from None
    if len(modes) < MIN_ROWS:
        raise ConfigError(f"{file}: {len(modes)} telemetry rows, too short a run to calibrate from or compare")
    cols = {c: np.asarray(v, dtype=float) for c, v in values.items()}
    return cols, np.asarray(modes), np.asarray(states)


def _load_mission(path: Path) -> tuple[LoadedMission | None, str]:
    """The run's own mission; a pipe path that no longer resolves falls back to the run's ``pipe.yaml`` copy."""
    file = path / MISSION_FILE
    if not file.is_file():
        return None, f"{path}: no {MISSION_FILE} in the run directory"
    try:
        return load_mission(file), ""
    except MissionFileError as exc:
        first = str(exc).splitlines()[0] if str(exc) else "invalid"
        if (path / "pipe.yaml").is_file():
            from airo_mission.mission.safe_yaml import parse_yaml

            try:
                text = file.read_text(encoding="utf-8")
                data = parse_yaml(text, str(file)).data
                if isinstance(data, dict) and isinstance(data.get("pipe"), str) and not data["pipe"].startswith("courses/"):
                    import yaml

                    data["pipe"] = "pipe.yaml"
                    return load_mission_text(yaml.safe_dump(data, sort_keys=False), str(file), path), ""
            except (MissionFileError, OSError, UnicodeDecodeError, yaml.YAMLError):
                pass
        return None, f"{file}: the run's mission cannot be loaded ({first})"


def read_run(path: str | Path) -> RunRecord:
    """Read one run directory; ConfigError when it is not one (missing or malformed telemetry, two runs' events)."""
    run_dir = Path(path)
    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir}: not a run directory (no such directory)")
    log, identity = read_run_events(run_dir)
    cols, modes, states, rows_run_id = _read_telemetry(run_dir, log)
    loaded, why = _load_mission(run_dir)
    # a run is known by its id: the events' (the rows are checked to be the same), else the rows' own
    key = identity.key or (rows_run_id or "")
    return RunRecord(run_dir, cols, modes, states, log.events, loaded, why, key, identity.run_id or rows_run_id)


def read_runs(paths: Iterable[str | Path]) -> tuple[list[RunRecord], list[str]]:
    """Each run once: (the runs, the paths left out as the same run again: the same directory, or a copy).

    A run is known by its ``run_id`` (a legacy record: by its ``run_started``
    line), so ``calibrate RUN RUN`` or a copy of RUN counts RUN once and its
    intervals are not narrowed by a repeat of the same data.
    """
    runs: list[RunRecord] = []
    seen: dict[str, Path] = {}
    repeats: list[str] = []
    for p in paths:
        run = read_run(p)
        if run.key and run.key in seen:
            repeats.append(f"{p} (the same run as {seen[run.key]})")
            continue
        if run.key:
            seen[run.key] = run.path
        runs.append(run)
    return runs, repeats


def tee_chainages_m(pipe: PipeNetwork) -> list[tuple[int, float, PipeTee]]:
    """(segment index, chainage of the tee's edge [m], tee) along the pipe (``mission/chainage.py``)."""
    return [(span.index, span.start_m, span.params) for span in tee_spans(pipe)]
