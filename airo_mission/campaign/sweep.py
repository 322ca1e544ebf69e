"""Design sweeps: ``--sweep NAME=V1,V2,...`` over robot, detector, noise or trajectory.

A sweep point is the mission with one parameter replaced everywhere it
applies, rebuilt through the same validating models, so a value the models
reject (a negative stiffness) is a clear :class:`ConfigError` before any
trial runs. Names:

* any :class:`RobotParams` field (``spring_stiffness_nm_per_deg``,
  ``spring_natural_angle_deg``, ``rubber_exponent``, ...): a robot override;
* ``threshold_deg`` (``moving_average``) or ``threshold_sigma`` (``cusum``,
  ``sea_torque``): the detector threshold of every T-branch step (per-attempt
  threshold adaptations are dropped so the value holds on every attempt); a
  detector without that parameter is an error naming the mission;
* any simulator noise field (``psi2_sigma_deg``, ``ar1_coefficient``, ...): the
  sim backend's noise, which a dry-run uses whatever the mission's backend;
* ``alpha_deg``, ``beta_deg``, ``omega_rad_s``: the eq. (17) trajectory of every
  T-branch step (an ``omega_rad_s`` adaptation is dropped likewise);
* ``as_built_offset_m``, ``as_built_scale``: the simulated pipe's as-built
  error against its map (``backend.sim.as_built``, docs/simulator.md); the
  engine still plans with the map.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Literal

from pydantic import ValidationError

from airo_mission.errors import AiroMissionError, ConfigError
from airo_mission.mission.backend_options import validated_options
from airo_mission.mission.loader import LoadedMission
from airo_mission.mission.model import THRESHOLD_FIELDS, Mission, NoiseOptions, Trajectory
from airo_mission.names import unknown_name
from airo_mission.parameter_ranges import check_parameter_range
from airo_mission.registry import BACKENDS, Registry
from airo_mission.robot.params import RobotParams, apply_overrides
from airo_mission.values import parse_number_list, split_assignment

__all__ = ["Sweep", "SweepKind", "sweep_names", "parse_sweep", "apply_parameter", "check_sweep", "with_detector"]

SweepKind = Literal["robot", "detector", "noise", "trajectory", "as_built"]

_DETECTOR_NAMES = THRESHOLD_FIELDS


def _robot_names() -> list[str]:
    return [n for n in RobotParams.model_fields if n != "name"]


def _noise_names() -> list[str]:
    return list(NoiseOptions.model_fields)


def _trajectory_names() -> list[str]:
    return [n for n in Trajectory.model_fields if n != "periods"]


AS_BUILT_NAMES = {"as_built_offset_m": "offset_m", "as_built_scale": "scale"}
"""Sweep name → field of the sim backend's ``as_built`` option."""


def sweep_names() -> dict[str, SweepKind]:
    """Every name ``--sweep`` accepts, with the kind of parameter it is."""
    names: dict[str, SweepKind] = {n: "robot" for n in _robot_names()}
    names.update({n: "detector" for n in _DETECTOR_NAMES})
    names.update({n: "noise" for n in _noise_names()})
    names.update({n: "trajectory" for n in _trajectory_names()})
    names.update({n: "as_built" for n in AS_BUILT_NAMES})
    return names


@dataclass(frozen=True)
class Sweep:
    """One swept parameter and its values, in the order given."""

    name: str
    kind: SweepKind
    values: tuple[float, ...]


def parse_sweep(text: str) -> Sweep:
    """``"NAME=V1,V2,..."`` into a :class:`Sweep`; unknown names get "did you mean"."""
    name, _ = split_assignment(text, "--sweep", "NAME=V1,V2,...")
    names = sweep_names()
    if name not in names:
        raise unknown_name("sweep parameter", name, names)
    name, values = parse_number_list(text)
    for value in values:
        check_parameter_range(name, value, "--sweep")  # robot parameters: their physical range
    if len(set(values)) != len(values):
        raise ConfigError(f"--sweep {name}: values repeat in '{text.partition('=')[2]}'")
    return Sweep(name, names[name], tuple(values))


def _rebuild(mission: Mission, data: dict[str, Any]) -> Mission:
    """The changed mission, validated as the loader does: its backend's options by the registry's ``Options``."""
    try:
        rebuilt = Mission.model_validate(data)
        spec = rebuilt.backend
        options = validated_options(Registry(BACKENDS, "backend").get(spec.name), spec.options)
        return rebuilt.model_copy(update={"backend": spec.with_options(options)})
    except ValidationError as exc:
        msgs = "; ".join(
            f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors()
        )
        raise ConfigError(f"mission '{mission.name}': {msgs}") from None


def _tbranch_params(data: dict[str, Any]) -> list[dict[str, Any]]:
    return [step["tbranch"] for step in data["steps"] if isinstance(step, dict) and "tbranch" in step]


def _drop_adaptation(params: dict[str, Any], field: str) -> None:
    adapt = (params.get("retry") or {}).get("adapt")
    if adapt and adapt.get(field) is not None:
        adapt[field] = None


def apply_parameter(loaded: LoadedMission, name: str, value: float) -> LoadedMission:
    """``loaded`` with parameter ``name`` set to ``value`` (see the module docstring)."""
    kind = sweep_names().get(name)
    if kind is None:
        raise unknown_name("parameter", name, sweep_names())
    mission = loaded.mission
    if kind == "robot":
        robot = apply_overrides(loaded.robot, {name: value})
        overrides = {**mission.robot_overrides, name: value}
        return dataclasses.replace(
            loaded, mission=mission.model_copy(update={"robot_overrides": overrides}), robot=robot
        )
    data = _dump(mission)
    if kind == "detector":
        for params in _tbranch_params(data):
            detector = params["detector"]
            for det_name in list(detector):
                detector[det_name] = {**(detector[det_name] or {}), name: value}
            _drop_adaptation(params, name)
        changed = dataclasses.replace(loaded, mission=_rebuild(mission, data))
        _check_detectors(changed)
        return changed
    elif kind == "trajectory":
        for params in _tbranch_params(data):
            params["trajectory"][name] = value
            _drop_adaptation(params, name)
    else:  # noise or as-built error: a dry-run always uses the sim backend
        sim = data["backend"].get("sim")
        if sim is None:
            sim = {"seed": 0, "noise": {}, "faults": []}
        if kind == "as_built":
            sim = {**sim, "as_built": {**(sim.get("as_built") or {}), AS_BUILT_NAMES[name]: value}}
        else:
            sim = {**sim, "noise": {**sim.get("noise", {}), name: value}}
        data["backend"] = {"sim": sim}
    return dataclasses.replace(loaded, mission=_rebuild(mission, data))


def with_detector(loaded: LoadedMission, spec: dict[str, dict[str, Any]]) -> LoadedMission:
    """``loaded`` with every T-branch step's detector replaced by ``spec`` (``{NAME: {params}}``).

    As ``replay --detector`` does: per-attempt threshold adaptations are
    dropped (they were written for the mission's own detector), and the name
    and parameters are checked by the registry and the detector's model.
    """
    mission = loaded.mission
    data = _dump(mission)
    for params in _tbranch_params(data):
        params["detector"] = {name: dict(p) for name, p in spec.items()}
        for field_name in THRESHOLD_FIELDS:
            _drop_adaptation(params, field_name)
    changed = dataclasses.replace(loaded, mission=_rebuild(mission, data))
    _check_detectors(changed)
    return changed


def _dump(mission: Mission) -> dict[str, Any]:
    """The mission as data, ready for :func:`_rebuild`."""
    return mission.model_dump(by_alias=True)


def _check_detectors(loaded: LoadedMission) -> None:
    """Detector parameters are checked by each detector's own model, which the engine's plan builds."""
    from airo_mission.engine.plan import make_plan

    try:
        make_plan(loaded)
    except AiroMissionError as exc:
        raise ConfigError(f"mission '{loaded.mission.name}': {exc}") from None


def check_sweep(missions: list[LoadedMission], sweep: Sweep) -> None:
    """Apply every value to every mission once, so bad values fail before any trial runs."""
    for loaded in missions:
        for value in sweep.values:
            try:
                apply_parameter(loaded, sweep.name, value)
            except AiroMissionError as exc:
                raise ConfigError(f"--sweep {sweep.name}={value:g}: {exc}") from None
