"""``--robot FILE`` and ``--set NAME=VALUE``: one robot's parameters and noise, applied to a loaded mission.

Every command that builds the simulator (``dry-run``, ``campaign``,
``emulate``, ``run --emulate``) takes the same two options. The robot file
comes first, ``--set`` on top of it; both change robot parameters
(:class:`~airo_mission.robot.params.RobotParams` fields) and the simulator's
sensor noise (:class:`~airo_mission.mission.model.NoiseOptions` fields) by
name. The mission's own file is not changed: the run directory's
``mission.yaml`` is the mission as written, so a run recorded with a hidden
robot does not give that robot away to ``calibrate``.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from airo_mission.errors import ConfigError
from airo_mission.mission.loader import LoadedMission
from airo_mission.mission.model import Mission, NoiseOptions, SimOptions
from airo_mission.names import unknown_name
from airo_mission.robot.files import RobotSettings, load_robot_file
from airo_mission.robot.params import RobotParams, apply_overrides, parse_set_options

__all__ = ["add_robot_arguments", "settings_from_args", "apply_settings", "settings_names", "sim_noise"]


def settings_names() -> dict[str, str]:
    """Every name ``--set`` takes here: robot parameters and noise fields, with their kind."""
    names = {n: "robot" for n in RobotParams.model_fields if n != "name"}
    names.update({n: "noise" for n in NoiseOptions.model_fields})
    return names


def add_robot_arguments(p: argparse.ArgumentParser, *, with_set: bool = True) -> None:
    """``--robot FILE`` (and ``--set NAME=VALUE``, repeatable) on a command's parser."""
    p.add_argument("--robot", metavar="FILE", help="robot parameter file (the format calibrate writes, docs/calibration.md)")
    if with_set:
        p.add_argument("--set", dest="robot_sets", action="append", metavar="NAME=VALUE",
                       help="a robot parameter or sensor-noise setting by name, e.g. psi2_sigma_deg=0.35 (repeatable)")


def settings_from_args(robot_file: str | Path | None, sets: list[str] | None) -> RobotSettings | None:
    """The robot file (if any) with ``--set`` values on top; None when neither was given."""
    if robot_file is None and not sets:
        return None
    settings = load_robot_file(robot_file) if robot_file is not None else RobotSettings()
    values = parse_set_options(sets)
    if not values:
        return settings
    names = settings_names()
    params: dict[str, float] = {}
    noise: dict[str, float] = {}
    for name, value in values.items():
        kind = names.get(name)
        if kind is None:
            raise unknown_name("robot parameter or noise setting", name, names)
        (params if kind == "robot" else noise)[name] = value
    try:
        NoiseOptions.model_validate({**settings.noise, **noise})
    except ValidationError as exc:
        msgs = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in exc.errors(include_url=False))
        raise ConfigError(f"--set: invalid noise setting: {msgs}") from None
    return settings.merged(RobotSettings(params, noise, settings.robot, ""))


def sim_noise(loaded: LoadedMission) -> dict[str, float]:
    """Noise fields of the mission's robot file that its backend does not carry (a CAN mission's dry-run)."""
    return dict(loaded.robot_noise) if loaded.mission.backend.name != "sim" else {}


def apply_settings(loaded: LoadedMission, settings: RobotSettings | None) -> LoadedMission:
    """``loaded`` with the settings' robot parameters and noise (the simulator's) applied.

    Parameters are applied on top of the mission's robot (its profile or
    robot file and ``robot_overrides``) and validated again; noise goes into
    the sim backend's options, which every dry-run and the emulator use.
    """
    noise = sim_noise(loaded)
    params: dict[str, float] = {}
    if settings is not None:
        params = settings.params
        noise.update(settings.noise)
    if not params and not noise:
        return loaded
    mission = loaded.mission
    robot = apply_overrides(loaded.robot, params) if params else loaded.robot
    if params:
        mission = mission.model_copy(update={"robot_overrides": {**mission.robot_overrides, **params}})
    if noise:
        mission = _with_noise(mission, noise)
    return dataclasses.replace(loaded, mission=mission, robot=robot)


def _with_noise(mission: Mission, noise: dict[str, float]) -> Mission:
    spec = mission.backend
    options = spec.options if spec.name == "sim" else {}
    sim: dict[str, Any] = dict(options.model_dump() if isinstance(options, BaseModel) else options)
    sim["noise"] = {**sim.get("noise", {}), **noise}
    return mission.model_copy(update={"backend": spec.model_validate({"sim": SimOptions.model_validate(sim)})})
