"""Files a mission refers to: the rule that keeps them inside the mission's folder, and ``robot: ROBOT.yaml``.

Split from :mod:`.loader`. A mission's ``robot:`` is a built-in profile name
(``airo-5.2``) or, when it ends in ``.yaml``/``.yml``, a robot file
(:mod:`airo_mission.robot.files`) resolved like ``pipe:``: relative to the
mission file and inside its folder. The robot file's noise settings go under
the mission's own ``backend.sim.noise`` (the mission's explicit values win).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from airo_mission.errors import ErrorItem, MissionFileError
from airo_mission.mission.backend_options import SimOptions
from airo_mission.mission.model import Mission
from airo_mission.mission.safe_yaml import ParsedYaml

__all__ = ["is_robot_file_ref", "mission_robot_file", "with_robot_noise"]


def _inside_mission_folder(ref: str, base_dir: Path | None, what: str) -> tuple[Path | None, str | None]:
    """(resolved path, None) when ``ref`` lies inside the mission's folder, else (None, why not).

    A mission file must not be able to make ``validate`` or a run read (and
    echo) files elsewhere (``/etc/shadow``, ``../secret``, ``/dev/zero``):
    the ``pipe:`` path and a replay backend's ``log_path`` must be relative
    and resolve, symlinks followed, inside the mission file's directory (the
    working directory for a mission given as text). Built-in ``courses/X``
    names are not paths and are not affected.
    """
    prefix = f"{what} must be inside the mission's folder"
    if Path(ref).is_absolute():
        return None, f"{prefix}: '{ref}' is an absolute path; give a path relative to the mission file"
    try:
        root = (base_dir if base_dir is not None else Path.cwd()).resolve()
        target = (root / ref).resolve()
    except (OSError, RuntimeError, ValueError) as exc:  # a symlink loop, a NUL byte
        return None, f"{prefix}: '{ref}' cannot be resolved ({exc})"
    if not target.is_relative_to(root):
        return None, f"{prefix}: '{ref}' leads outside {root}"
    return target, None




def is_robot_file_ref(ref: str | None) -> bool:
    """A mission's ``robot:`` names a robot file (``unit3.yaml``) rather than a built-in profile."""
    return isinstance(ref, str) and ref.lower().endswith((".yaml", ".yml"))


def mission_robot_file(ref: str, base_dir: Path | None, parsed: ParsedYaml) -> tuple[Any, list[ErrorItem], list[ErrorItem]]:
    """(robot settings or None, errors at the mission's ``robot`` key, errors inside the robot file).

    Resolved like ``pipe:``: relative to the mission file and inside its folder.
    """
    from airo_mission.robot.files import load_robot_file

    line, col = parsed.positions.of_value(("robot",))
    target, why = _inside_mission_folder(ref, base_dir, "robot file")
    if why is not None or target is None:
        return None, [ErrorItem(parsed.file, line, col, "robot", why or "robot file cannot be resolved")], []
    shown = os.path.normpath(str(Path(ref) if base_dir is None else base_dir / ref))
    try:
        return load_robot_file(target, shown), [], []
    except MissionFileError as exc:
        first = exc.errors[0] if exc.errors else None
        if first is not None and first.line == 0:
            return None, [ErrorItem(parsed.file, line, col, "robot", f"robot file '{ref}': {first.message}")], []
        n = len(exc.errors)
        return None, [ErrorItem(parsed.file, line, col, "robot", f"robot file '{ref}' has {n} error"
                                f"{'s' if n != 1 else ''} (see {shown})")], list(exc.errors)


def with_robot_noise(mission: Mission, noise: dict[str, float]) -> Mission:
    """The robot file's noise under the mission's own sim noise settings (the mission's explicit ones win)."""
    spec = mission.backend
    options = spec.options
    if not noise or not isinstance(options, SimOptions):
        return mission  # the noise is the simulator's; another backend's options have none
    own = options.noise
    merged = {**noise, **{k: getattr(own, k) for k in own.model_fields_set}}
    sim = options.model_copy(update={"noise": own.model_validate(merged)})
    return mission.model_copy(update={"backend": spec.with_options(sim)})
