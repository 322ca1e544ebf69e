"""Robot parameter files: one robot's parameters and sensor noise, as ``calibrate`` writes them.

A robot file describes *this* robot (its spring, rubber, potentiometer noise)
as overrides of a built-in profile, so that a dry-run, a campaign or the CAN
emulator simulates the robot the inspector really has::

    version: 1
    name: airo-5.2-unit-3
    base: airo-5.2                 # built-in profile the overrides apply to
    params:                        # any RobotParams field, by name
      spring_stiffness_nm_per_deg: 0.01276
    noise:                         # any simulator noise field (NoiseOptions), by name
      psi2_sigma_deg: 0.35

It is checked like a mission file, through the same safe YAML loader:
unknown names get "did you mean", values outside the parameter's range and
combinations that make an invalid robot are reported at their line and
column, all at once, as a :class:`~airo_mission.errors.MissionFileError`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Field, ValidationError, create_model

from airo_mission.errors import ErrorItem, MissionFileError
from airo_mission.mission.backend_options import NoiseOptions
from airo_mission.mission.pipe import StrictModel
from airo_mission.mission.positions import pydantic_errors
from airo_mission.mission.safe_yaml import parse_yaml
from airo_mission.mission.textfile import read_text
from airo_mission.robot.params import PROFILES, RobotParams

__all__ = ["RobotFile", "RobotSettings", "load_robot_file", "robot_file_text", "ROBOT_FILE_SUFFIXES"]

ROBOT_FILE_SUFFIXES = (".yaml", ".yml")
"""A mission's ``robot:`` naming a file ends like this; anything else is a profile name."""


def _overrides_model() -> Any:
    """Every RobotParams field (but ``name``) as an optional field with the same constraints."""
    fields: dict[str, Any] = {}
    for name, info in RobotParams.model_fields.items():
        if name == "name":
            continue
        kind: Any = Annotated[float, *info.metadata] if info.metadata else float
        fields[name] = (kind | None, Field(None, description=info.description))
    return create_model(
        "RobotParamOverrides",
        __config__=ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False),
        **fields,
    )


RobotParamOverrides = _overrides_model()


class RobotFile(StrictModel):
    """The schema of a robot file (see the module docstring)."""

    version: Literal[1] = 1
    name: str = Field("robot", min_length=1, max_length=200, description="this robot's name")
    base: Literal[tuple(PROFILES)] = Field("airo-5.2", description="built-in profile the overrides apply to")  # type: ignore[valid-type]
    params: RobotParamOverrides = Field(default_factory=RobotParamOverrides)  # type: ignore[valid-type]
    noise: NoiseOptions = NoiseOptions()
    notes: str = Field("", max_length=20_000, description="free text (calibrate writes its sources here)")


@dataclass(frozen=True)
class RobotSettings:
    """What a robot file (or ``--set``) changes: robot parameters and noise fields, by name."""

    params: dict[str, float] = field(default_factory=dict)
    noise: dict[str, float] = field(default_factory=dict)
    robot: RobotParams = RobotParams()
    source: str = ""

    def merged(self, other: RobotSettings) -> RobotSettings:
        """``other`` on top of this (``--set`` after ``--robot``)."""
        from airo_mission.robot.params import apply_overrides

        params = {**self.params, **other.params}
        return RobotSettings(params, {**self.noise, **other.noise},
                             apply_overrides(self.robot, other.params), other.source or self.source)


def load_robot_file(path: str | Path, file: str | None = None) -> RobotSettings:
    """Read and check one robot file; :class:`MissionFileError` lists every problem with FILE:LINE:COL."""
    name = str(path) if file is None else file
    text, _ = read_text(path, name)
    return robot_settings_from_text(text, name)


def robot_settings_from_text(text: str, file: str) -> RobotSettings:
    """The settings of a robot file's ``text`` (``file`` names it in errors)."""
    parsed = parse_yaml(text, file, what="robot file")
    errors = list(parsed.errors)
    if not isinstance(parsed.data, dict) or "steps" in parsed.data or "segments" in parsed.data:
        raise MissionFileError(file, [ErrorItem(file, 1, 1, "", "not a robot file (a mission or pipe file?): "
                                                "a robot file has base, params and noise")])
    try:
        model = RobotFile.model_validate(parsed.data)
    except ValidationError as exc:
        errors += pydantic_errors(exc, parsed.data, parsed.positions, file, root=RobotFile,
                                  hints=parsed.hints, skip=parsed.flagged)
        raise MissionFileError(file, sorted(errors, key=lambda e: (e.line, e.column))) from None
    raw: dict[str, Any] = dict(model.params)
    params = {k: float(v) for k, v in raw.items() if v is not None}
    noise = {k: float(getattr(model.noise, k)) for k in model.noise.model_fields_set}
    base = PROFILES[model.base]
    try:
        robot = RobotParams.model_validate({**base.model_dump(), **params, "name": model.name})
    except ValidationError as exc:
        line, col = parsed.positions.of_key(("params",))
        for err in exc.errors(include_url=False):
            msg = str(err["msg"]).removeprefix("Value error, ")
            errors.append(ErrorItem(file, line, col, "params", f"these parameters make an invalid robot: {msg}"))
    if errors:
        raise MissionFileError(file, sorted(errors, key=lambda e: (e.line, e.column)))
    return RobotSettings(params, noise, robot, file)


def robot_file_text(name: str, params: dict[str, float], noise: dict[str, float],
                    comments: dict[str, str] | None = None, header: str = "", base: str = "airo-5.2") -> str:
    """A commented robot file; ``comments`` by field name go at the end of that field's line."""
    notes = comments or {}
    lines = [f"# {line}".rstrip() for line in header.splitlines()] if header else []
    lines += ["version: 1", f"name: {_quote(name)}", f"base: {base}"]
    for section, values in (("params", params), ("noise", noise)):
        if not values:
            lines.append(f"{section}: {{}}")
            continue
        lines.append(f"{section}:")
        for key, value in values.items():
            comment = f"  # {notes[key]}" if key in notes else ""
            lines.append(f"  {key}: {_number(value)}{comment}")
    return "\n".join(lines) + "\n"


def _number(value: float) -> str:
    """A float the YAML 1.1 loader reads as a number (``1e-05`` would be text): a dot, a signed exponent."""
    if value != 0.0 and not (1e-3 <= abs(value) < 1e6):
        return f"{value:.6e}"
    text = f"{value:.6g}"
    return text if "." in text or "e" in text else text + ".0"


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'
