"""Loading mission and pipe files (first version: plain safe YAML, no positions yet).

Public API (kept stable while the loader grows its safety caps and error
positions): :func:`load_mission`, :func:`load_pipe`, :class:`LoadedMission`.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import yaml
from pydantic import ValidationError

from airo_mission.errors import ErrorItem, MissionFileError
from airo_mission.mission.model import Mission
from airo_mission.mission.pipe import PipeNetwork
from airo_mission.robot.params import RobotParams, apply_overrides, robot_profile

__all__ = ["LoadedMission", "load_mission", "load_pipe", "builtin_courses"]


@dataclass(frozen=True)
class LoadedMission:
    """A validated mission with everything it refers to resolved."""

    path: str
    text: str
    sha256: str
    mission: Mission
    pipe: PipeNetwork | None
    robot: RobotParams


def builtin_courses() -> list[str]:
    """Names of the built-in pipe networks (``courses/A`` ... ``courses/J``)."""
    root = resources.files("airo_mission.mission") / "courses"
    return sorted(f"courses/{p.name[:-5]}" for p in root.iterdir() if p.name.endswith(".yaml"))


def _errors(file: str, exc: ValidationError) -> MissionFileError:
    items = [
        ErrorItem(file, 0, 0, ".".join(str(p) for p in e["loc"]), e["msg"]) for e in exc.errors()
    ]
    return MissionFileError(file, items)


def load_pipe(ref: str, base_dir: Path | None = None) -> PipeNetwork:
    """A pipe network by built-in name (``courses/D``) or path (relative to ``base_dir``)."""
    if ref.startswith("courses/") and ref in builtin_courses():
        text = (resources.files("airo_mission.mission") / "courses" / f"{ref[8:]}.yaml").read_text()
        file = ref
    else:
        path = Path(ref) if base_dir is None else base_dir / ref
        file = str(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise MissionFileError(file, [ErrorItem(file, 0, 0, "", f"cannot read: {exc.strerror}")]) from None
    try:
        return PipeNetwork.model_validate(yaml.safe_load(text))
    except ValidationError as exc:
        raise _errors(file, exc) from None


def load_mission(path: str | Path) -> LoadedMission:
    """Read, validate and resolve one mission file; MissionFileError lists every problem."""
    file = str(path)
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise MissionFileError(file, [ErrorItem(file, 0, 0, "", f"cannot read: {exc.strerror}")]) from None
    text = raw.decode("utf-8")
    try:
        mission = Mission.model_validate(yaml.safe_load(text))
    except ValidationError as exc:
        raise _errors(file, exc) from None
    robot = apply_overrides(robot_profile(mission.robot), mission.robot_overrides)
    pipe = load_pipe(mission.pipe, Path(path).parent) if mission.pipe else None
    return LoadedMission(file, text, hashlib.sha256(raw).hexdigest(), mission, pipe, robot)
