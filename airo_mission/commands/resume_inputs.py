"""The command line's overrides as a run records them, and a resume's: the first segment's settings again.

A run records what it was given (``--detector``, ``--set``, ``--robot``) in
its resolved inputs (engine/identity.py). ``run --resume`` given none of them
continues with exactly the recorded ones, applied the same way as the first
segment applied them; given others, the session refuses the resume and names
the difference (a changed pipe or robot file is refused the same way).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from airo_mission.bounded_io import read_json
from airo_mission.calibration.settings import apply_settings, settings_from_args
from airo_mission.errors import AiroMissionError
from airo_mission.mission.loader import LoadedMission
from airo_mission.parameter_ranges import check_parameter_ranges
from airo_mission.robot.params import parse_set_options
from airo_mission.values import parse_detector

__all__ = ["command_overrides", "recorded_overrides", "apply_recorded"]

#: argparse destinations of the overrides, as recorded (``sets``: dry-run's, ``robot_sets``: the emulator's)
_KEYS = ("detector", "sets", "robot_sets", "robot")


def command_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The overrides given on this command line (only those given), in a JSON-safe form."""
    out: dict[str, Any] = {}
    for key in _KEYS:
        value = getattr(args, key, None)
        if value is None or value == []:
            continue
        out[key] = [str(v) for v in value] if isinstance(value, list) else str(value)
    return out


def recorded_overrides(run_dir: Path) -> dict[str, Any]:
    """The overrides the run in ``run_dir`` recorded in its checkpoint (empty when none or unreadable)."""
    try:
        doc = read_json(Path(run_dir) / "checkpoint.json")
    except (AiroMissionError, OSError):
        return {}  # the resume's own checks say what is wrong with the checkpoint
    inputs = doc.get("inputs") if isinstance(doc, dict) else None
    overrides = inputs.get("overrides") if isinstance(inputs, dict) else None
    return {k: v for k, v in overrides.items() if k in _KEYS} if isinstance(overrides, dict) else {}


def apply_recorded(
    loaded: LoadedMission, overrides: dict[str, Any]
) -> tuple[LoadedMission, dict[str, dict[str, Any]] | None]:
    """``loaded`` with recorded overrides applied as the first segment applied them, and its detector override."""
    from airo_mission.campaign.sweep import apply_parameter

    robot = overrides.get("robot")
    loaded = apply_settings(loaded, settings_from_args(robot, list(overrides.get("robot_sets") or []) or None))
    for name, value in check_parameter_ranges(parse_set_options(list(overrides.get("sets") or []))).items():
        loaded = apply_parameter(loaded, name, value)
    spec = overrides.get("detector")
    return loaded, parse_detector(spec) if isinstance(spec, str) else None
