"""A run's identity: the resolved inputs it was made with, recorded so a resume can be refused or matched.

The mission file's bytes are not the whole input of a run: the pipe and
robot files it names, every override given on the command line
(``--detector``, ``--set``, ``--robot``) and the detector each T-branch step
actually ran with decide what the robot does. :func:`run_inputs` records
them (hashes of the files' bytes as written, hashes and values of what they
resolved to, the overrides as given); the session puts it into
``run_started``, every checkpoint and ``summary.json``. A resume computes
the same for what it is about to run and :func:`differences` names every
input that changed (``--resume`` is then refused with them listed), so a
resumed segment runs with exactly the first segment's settings.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from airo_mission.mission.loader import LoadedMission
from airo_mission.mission.model import step_kind, step_params

__all__ = ["run_inputs", "differences", "file_sha256", "INPUTS_VERSION"]

INPUTS_VERSION = 1
#: differing values named one by one in a refusal, at most (the rest are counted)
_MAX_NAMED = 6


def _sha(doc: Any) -> str:
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


def file_sha256(path: Path) -> str | None:
    """sha256 of a file's bytes as written (None when it cannot be read: a built-in course, a profile name)."""
    try:
        if path.is_file():
            return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None
    return None


def _referenced_file(loaded: LoadedMission, ref: str | None) -> dict[str, Any] | None:
    """The file a mission field names (``pipe:``, ``robot:``), relative to the mission file, with its hash."""
    if not ref or ref.startswith("courses/"):
        return None
    path = Path(ref) if Path(ref).is_absolute() else Path(loaded.path).parent / ref
    digest = file_sha256(path)
    return None if digest is None else {"path": ref, "sha256": digest}


def _dump(model: Any) -> Any:
    return model.model_dump(mode="json") if hasattr(model, "model_dump") else model


def _detectors(loaded: LoadedMission, detector_override: dict[str, Any] | None) -> dict[str, Any]:
    """Step index → the detector spec its T-branch runs with (the override replaces every one)."""
    out: dict[str, Any] = {}
    for i, step in enumerate(loaded.mission.steps):
        if step_kind(step) == "tbranch":
            out[str(i)] = detector_override if detector_override is not None else _dump(step_params(step).detector)
    return out


def run_inputs(
    loaded: LoadedMission,
    *,
    detector_override: dict[str, Any] | None = None,
    overrides: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The resolved inputs of a run of ``loaded`` (after ``--set``/``--robot``) with these overrides."""
    mission = loaded.mission
    robot = _dump(loaded.robot)
    return {
        "version": INPUTS_VERSION,
        "mission_sha256": loaded.sha256,
        "mission_resolved_sha256": _sha(_dump(mission)),
        "pipe_file": _referenced_file(loaded, mission.pipe if isinstance(mission.pipe, str) else None),
        "pipe_sha256": None if loaded.pipe is None else _sha(_dump(loaded.pipe)),
        "robot_file": _referenced_file(loaded, mission.robot if isinstance(mission.robot, str) else None),
        "robot_sha256": _sha(robot),
        "robot": robot,
        "detectors": _detectors(loaded, detector_override),
        "overrides": dict(overrides or {}),
    }


def _flat(doc: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(doc, dict):
        out: dict[str, Any] = {}
        for k, v in doc.items():
            out.update(_flat(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    return {prefix: doc}


def _named(what: str, old: Any, new: Any) -> list[str]:
    a, b = _flat(old), _flat(new)
    keys = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
    named = [f"{what} {k}: {a.get(k)!r} -> {b.get(k)!r}" for k in keys[:_MAX_NAMED]]
    if len(keys) > _MAX_NAMED:
        named.append(f"{what}: {len(keys) - _MAX_NAMED} more")
    return named


def _file_change(what: str, old: Any, new: Any) -> list[str]:
    if old == new:
        return []
    if isinstance(old, dict) and isinstance(new, dict) and old.get("path") == new.get("path"):
        return [f"the {what} file {old.get('path')} changed since the run (sha256 {str(old.get('sha256'))[:12]}… -> "
                f"{str(new.get('sha256'))[:12]}…)"]
    return [f"the {what} file: {old and old.get('path')!r} -> {new and new.get('path')!r}"]


def differences(recorded: dict[str, Any], now: dict[str, Any]) -> list[str]:
    """What differs between a run's recorded inputs and a resume's, one phrase each (empty: the same run)."""
    if not recorded:
        return []  # a checkpoint written before inputs were recorded (version 2): nothing to compare
    out = _file_change("pipe", recorded.get("pipe_file"), now.get("pipe_file"))
    if not out and recorded.get("pipe_sha256") != now.get("pipe_sha256"):
        out.append("the pipe network the mission resolves to changed since the run")
    out += _file_change("robot", recorded.get("robot_file"), now.get("robot_file"))
    if recorded.get("robot_sha256") != now.get("robot_sha256"):
        out += _named("robot parameter", recorded.get("robot"), now.get("robot"))
    if recorded.get("detectors") != now.get("detectors"):
        out += _named("detector of step", recorded.get("detectors"), now.get("detectors"))
    if recorded.get("overrides") != now.get("overrides"):
        out += _named("override", recorded.get("overrides"), now.get("overrides"))
    if not out and recorded.get("mission_resolved_sha256") != now.get("mission_resolved_sha256"):
        out.append("the mission's resolved settings (--set) changed since the run")
    return out
