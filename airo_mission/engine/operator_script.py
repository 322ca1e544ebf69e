"""Operator scripts for drills and tests: ``--operator-script FILE``, a YAML list of timed commands.

Each entry is ``{at_s: NUMBER | at_m: NUMBER, command: NAME, args: {...}}``:
``at_s`` is run time (seconds since the mission's first frame: simulated in
a dry-run, the robot's over CAN), ``at_m`` odometry. An entry is applied at
the first tick at or after its time (or distance), once, in file order, as
source ``script``; in a dry-run that makes a drill deterministic. The file is
read with the project's safe YAML loader, and every error names
FILE:LINE:COL like a mission file's.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError, model_validator

from airo_mission.engine.operator import COMMANDS, OperatorCommand, parse_command
from airo_mission.errors import AiroMissionError, ErrorItem, MissionFileError
from airo_mission.mission.positions import pydantic_errors
from airo_mission.mission.safe_yaml import parse_yaml, read_text

__all__ = ["ScriptEntry", "OperatorScript", "load_operator_script", "MAX_SCRIPT_ENTRIES"]

MAX_SCRIPT_ENTRIES = 10_000


class ScriptEntry(BaseModel):
    """One timed command of an operator script."""

    model_config = ConfigDict(extra="forbid")

    at_s: float | None = Field(None, ge=0, le=86_400, allow_inf_nan=False, description="run time [s]")
    at_m: float | None = Field(None, ge=-1000, le=1000, allow_inf_nan=False, description="odometry [m]")
    command: str = Field(description=f"one of {', '.join(COMMANDS)}")
    args: dict[str, Any] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _one_trigger(self) -> ScriptEntry:
        if (self.at_s is None) == (self.at_m is None):
            raise ValueError("give exactly one of at_s (run time) or at_m (odometry)")
        return self


_SCRIPT = TypeAdapter(Annotated[list[ScriptEntry], Field(max_length=MAX_SCRIPT_ENTRIES)])


class OperatorScript:
    """The entries of one script, polled by the runner each tick."""

    def __init__(self, entries: list[tuple[ScriptEntry, OperatorCommand]]) -> None:
        self.entries = entries
        self._done = [False] * len(entries)
        self._left = len(entries)

    def poll(self, run_t_s: float, distance_m: float) -> list[OperatorCommand]:
        """The commands due now, in file order (each once)."""
        if not self._left:
            return []
        due = []
        for i, (entry, command) in enumerate(self.entries):
            if self._done[i]:
                continue
            if (entry.at_s is not None and run_t_s >= entry.at_s - 1e-9) or (
                entry.at_m is not None and distance_m >= entry.at_m - 1e-9
            ):
                self._done[i] = True
                self._left -= 1
                due.append(command)
        return due


def load_operator_script(path: str | Path) -> OperatorScript:
    """Read and check a script; MissionFileError (FILE:LINE:COL per error) when it is not a valid one."""
    file = str(path)
    text, _raw = read_text(path)
    parsed = parse_yaml(text, file, what="operator script (entries {at_s | at_m, command, args})", root=list)
    data = parsed.data
    if parsed.errors:
        raise MissionFileError(file, parsed.errors)
    try:
        entries = _SCRIPT.validate_python(data)
    except ValidationError as exc:
        raise MissionFileError(file, pydantic_errors(exc, data, parsed.positions, file)) from None
    errors, out = [], []
    for i, entry in enumerate(entries):
        try:
            out.append((entry, parse_command(entry.command, entry.args, "script")))
        except AiroMissionError as exc:
            line, col = parsed.positions.best((i, "command"), entry.command)
            errors.append(ErrorItem(file, line, col, f"{i}.command", str(exc)))
    if errors:
        raise MissionFileError(file, errors)
    return OperatorScript(out)
