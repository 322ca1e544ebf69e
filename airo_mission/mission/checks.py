"""Checks that need the robot profile or the plugin registries, each error at its line.

The schema alone cannot say that 0.1 m/s is too fast: that depends on the
robot the mission names (and its ``robot_overrides``). Detector, plugin step
and plugin backend parameters are checked by the plugin's own pydantic model
(its ``Params`` / ``Options`` class attribute), found through the registries.
These checks also run on the parts of a mission that did validate when other
parts did not, so one pass reports every error of the file.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

from pydantic import BaseModel, TypeAdapter, ValidationError

from airo_mission.errors import ErrorItem, UnknownNameError
from airo_mission.mission.model import (
    BUILTIN_STEP_KINDS,
    DEFAULT_DETECTOR,
    BackendSpec,
    BendParams,
    ControlDefaults,
    Mission,
    PluginStep,
    ReturnParams,
    Safety,
    Step,
    StraightParams,
    TBranchParams,
    TBranchStep,
    step_kind,
    step_params,
)
from airo_mission.mission.positions import PathT, PositionMap, dotted, pydantic_errors
from airo_mission.names import suggest
from airo_mission.registry import (
    BACKENDS,
    DETECTORS,
    PROJECT_DISTRIBUTION,
    STEPS,
    PluginLoadError,
    Registry,
    canonical_distribution,
    plugin_distributions,
)
from airo_mission.robot.params import PROFILES, RobotParams

__all__ = ["Registries", "MissionParts", "check_robot_and_plugins", "STEP_ADAPTER"]

STEP_ADAPTER: TypeAdapter[Any] = TypeAdapter(Step)
BUILTIN_BACKENDS = ("sim", "can", "replay")


@dataclass
class Registries:
    """The three plugin registries a mission's names are checked against."""

    backends: Registry
    steps: Registry
    detectors: Registry

    @classmethod
    def from_entry_points(cls) -> Registries:
        return cls(
            Registry(BACKENDS, "backend"), Registry(STEPS, "step"), Registry(DETECTORS, "detector")
        )


@lru_cache(maxsize=1)
def installed_plugins() -> dict[str, str]:
    """Installed plugin distributions, canonical name → name (package metadata, read once)."""
    return plugin_distributions()


@lru_cache(maxsize=1)
def default_registries() -> Registries:
    """Registries from the installed entry points (read once: scanning them costs ~2 ms)."""
    return Registries.from_entry_points()


@dataclass
class MissionParts:
    """The pieces of a mission the checks need; None where that piece is invalid."""

    robot: str | None
    overrides: dict[str, Any]
    control: ControlDefaults | None
    safety: Safety | None
    backend: BackendSpec | None
    steps: list[BaseModel | None] = field(default_factory=list)
    pipe: str | None = None

    @classmethod
    def from_mission(cls, m: Mission) -> MissionParts:
        return cls(m.robot, dict(m.robot_overrides), m.control, m.safety, m.backend,
                   list(m.steps), m.pipe)

    @classmethod
    def from_data(cls, data: dict[str, Any]) -> MissionParts:
        """Each part validated on its own, so one bad field does not hide the rest."""

        def part(model: type[BaseModel], key: str, default: Any) -> Any:
            if key not in data:
                return default
            try:
                return model.model_validate(data[key])
            except ValidationError:
                return None

        steps_raw = data.get("steps")
        steps: list[BaseModel | None] = []
        if isinstance(steps_raw, list):
            for item in steps_raw:
                try:
                    steps.append(STEP_ADAPTER.validate_python(item))
                except ValidationError:
                    steps.append(None)
        robot = data.get("robot", "airo-5.2")
        overrides = data.get("robot_overrides")
        pipe = data.get("pipe")
        return cls(
            robot if isinstance(robot, str) else None,
            overrides if isinstance(overrides, dict) else {},
            part(ControlDefaults, "control", ControlDefaults.model_validate({})),
            part(Safety, "safety", Safety.model_validate({})),
            part(BackendSpec, "backend", BackendSpec.model_validate({"sim": {}})),
            steps,
            pipe if isinstance(pipe, str) and pipe else None,
        )


def _get(data: Any, path: PathT) -> Any:
    for part in path:
        if isinstance(data, dict) and part in data:
            data = data[part]
        elif isinstance(data, list) and isinstance(part, int) and 0 <= part < len(data):
            data = data[part]
        else:
            return None
    return data


class _Report:
    def __init__(self, file: str, data: Any, positions: PositionMap) -> None:
        self.file, self.data, self.positions = file, data, positions
        self.items: list[ErrorItem] = []
        #: (what, name, registry, path) of every backend, step kind and detector found in a registry
        self.used: list[tuple[str, str, Registry, PathT]] = []

    def at(self, path: PathT, message: str, *, key: bool = False) -> None:
        if key:
            line, col = self.positions.of_key(path)
        else:
            line, col = self.positions.best(path, _get(self.data, path))
        self.items.append(ErrorItem(self.file, line, col, dotted(path), message))


def _num(x: float) -> str:
    return f"{x:g}"


def _robot(parts: MissionParts, rep: _Report) -> RobotParams | None:
    if parts.robot is None:
        return None
    known_profile = parts.robot in PROFILES
    if not known_profile:
        rep.at(("robot",), f"unknown robot profile '{parts.robot}'{suggest(parts.robot, PROFILES)};"
               f" known: {', '.join(sorted(PROFILES))}")
    base = PROFILES.get(parts.robot, PROFILES["airo-5.2"])
    names = set(RobotParams.model_fields) - {"name"}
    good: dict[str, float] = {}
    for key, value in parts.overrides.items():
        path = ("robot_overrides", key)
        if key not in names:
            rep.at(path, f"unknown robot parameter '{key}'{suggest(str(key), names)}", key=True)
        elif isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
            good[key] = float(value)
        # other values: the schema reports them
    try:
        robot = RobotParams.model_validate({**base.model_dump(), **good})
        # Limits are checked only against a profile that exists.
        return robot if known_profile else None
    except ValidationError as exc:
        for err in exc.errors(include_url=False):
            name = str(err["loc"][0]) if err["loc"] else ""
            msg = str(err["msg"]).removeprefix("Value error, ")
            if name in good:
                rep.at(("robot_overrides", name), f"{msg}, got {_num(good[name])}")
            else:
                rep.at(("robot_overrides",), f"these overrides make an invalid robot: {msg}", key=True)
        return None


def _speed(path: PathT, speed: float | None, max_speed: float, rep: _Report) -> None:
    if speed is not None and speed > max_speed:
        rep.at(path, f"speed {_num(speed)} m/s is over the robot's maximum "
               f"of {_num(max_speed)} m/s (max_speed_mps)")


def _joint_span(path: PathT, alpha_deg: float, beta_deg: float, robot: RobotParams, rep: _Report) -> None:
    """θ3 = −α·cos(ωt) + β (eq. 17) spans [β−α, β+α]; both ends must be reachable."""
    top = alpha_deg + beta_deg
    bottom = beta_deg - alpha_deg
    if top > robot.middle_joint_max_deg:
        rep.at(path, f"alpha_deg + beta_deg = {_num(top)}° is beyond the middle "
               f"joint's range (middle_joint_max_deg {_num(robot.middle_joint_max_deg)}°)")
    if bottom < robot.middle_joint_min_deg:
        rep.at(path, f"beta_deg - alpha_deg = {_num(bottom)}° is beyond the middle "
               f"joint's range (middle_joint_min_deg {_num(robot.middle_joint_min_deg)}°)")


def _raw_number(mapping: Any, key: str) -> float | None:
    """A finite number the file gives for ``key`` (booleans and strings are the schema's business)."""
    if not isinstance(mapping, dict):
        return None
    value = mapping.get(key)
    if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
        return float(value)
    return None


def _raw_step(data: dict[str, Any], index: int) -> tuple[str, dict[str, Any]] | None:
    """``(kind, fields)`` of a built-in step as written in the file, or None."""
    steps = data.get("steps")
    if not isinstance(steps, list) or index >= len(steps):
        return None
    entry = steps[index]
    if not isinstance(entry, dict) or len(entry) != 1:
        return None
    ((kind, fields),) = entry.items()
    if kind not in BUILTIN_STEP_KINDS or not isinstance(fields, dict):
        return None
    return str(kind), fields


def _limits(parts: MissionParts, robot: RobotParams, rep: _Report, data: dict[str, Any] | None = None) -> None:
    max_speed = robot.max_speed_mps
    safety = parts.safety
    _speed(("control", "speed_mps"), parts.control.speed_mps if parts.control else None, max_speed, rep)
    if safety is not None:
        if safety.max_joint_torque_nm > robot.max_continuous_torque_nm:
            rep.at(("safety", "max_joint_torque_nm"),
                   f"{_num(safety.max_joint_torque_nm)} Nm is over the robot's continuous joint "
                   f"torque of {_num(robot.max_continuous_torque_nm)} Nm (Table I)")
        if safety.peak_joint_torque_nm > robot.peak_torque_nm:
            rep.at(("safety", "peak_joint_torque_nm"),
                   f"{_num(safety.peak_joint_torque_nm)} Nm is over the robot's peak joint "
                   f"torque of {_num(robot.peak_torque_nm)} Nm (Table I)")
    torque_limit = safety.max_joint_torque_nm if safety is not None else None

    def torque(path: PathT, value: float | None) -> None:
        if value is not None and torque_limit is not None and abs(value) > torque_limit:
            rep.at(path, f"|{_num(value)}| Nm is over the joint torque limit of "
                   f"{_num(torque_limit)} Nm (safety.max_joint_torque_nm)")

    if parts.control is not None:
        torque(("control", "torque_nm"), parts.control.torque_nm)
    for i, step in enumerate(parts.steps):
        if step is None:
            # the schema rejected something else in this step: its speed, torque and
            # trajectory are still checked as written, so one run reports every error
            raw = _raw_step(data or {}, i)
            if raw is not None:
                _raw_limits(raw, ("steps", i, raw[0]), max_speed, torque, robot, rep)
            continue
        if isinstance(step, PluginStep):
            continue
        kind = step_kind(step)
        params = step_params(step)
        base: PathT = ("steps", i, kind)
        _speed((*base, "speed_mps"), getattr(params, "speed_mps", None), max_speed, rep)
        if isinstance(params, StraightParams | BendParams | TBranchParams):
            torque((*base, "torque_nm"), params.torque_nm)
        if isinstance(params, TBranchParams):
            _trajectory(params, base, robot, rep)
        elif isinstance(params, ReturnParams):
            pass


def _raw_limits(
    raw: tuple[str, dict[str, Any]],
    base: PathT,
    max_speed: float,
    torque: Callable[[PathT, float | None], None],
    robot: RobotParams,
    rep: _Report,
) -> None:
    """The robot limits of one schema-invalid step, on the values the file gives.

    Only values the schema itself accepts are judged here (a positive speed, α
    in (0, 90]°, β in [−90, 90]°), so no field gets two errors.
    """
    kind, fields = raw
    _speed((*base, "speed_mps"), _raw_number(fields, "speed_mps"), max_speed, rep)
    if kind in ("straight", "bend", "tbranch"):
        torque((*base, "torque_nm"), _raw_number(fields, "torque_nm"))
    if kind != "tbranch":
        return
    traj = fields.get("trajectory")
    alpha, beta = _raw_number(traj, "alpha_deg"), _raw_number(traj, "beta_deg")
    if alpha is None or beta is None or not (0.0 < alpha <= 90.0 and -90.0 <= beta <= 90.0):
        return
    _joint_span((*base, "trajectory", "alpha_deg"), alpha, beta, robot, rep)


def _trajectory(params: TBranchParams, base: PathT, robot: RobotParams, rep: _Report) -> None:
    """The trajectory's joint span (eq. 17) and peak joint speed must be within the robot's."""
    traj = params.trajectory
    path = (*base, "trajectory")
    _joint_span((*path, "alpha_deg"), traj.alpha_deg, traj.beta_deg, robot, rep)
    omegas = [traj.omega_rad_s]
    adapt = params.retry.adapt
    if adapt is not None and adapt.omega_rad_s:
        omegas += adapt.omega_rad_s
    # Peak joint speed of eq. (17): |dθ3/dt| = α·ω.
    peak = max(math.radians(traj.alpha_deg) * w for w in omegas)
    if peak > robot.joint_speed_rad_s:
        rep.at((*path, "omega_rad_s"), f"the trajectory's peak joint speed alpha·omega = "
               f"{peak:.2f} rad/s is over the joint's {_num(robot.joint_speed_rad_s)} rad/s "
               "(joint_speed_rad_s, Table I)")
    if adapt is not None:
        apath = (*base, "retry", "adapt")
        for name in ("threshold_deg", "omega_rad_s", "backoff_m"):
            values = getattr(adapt, name)
            if not values:
                continue
            if len(values) > params.retry.attempts:
                rep.at((*apath, name), f"{len(values)} values for {params.retry.attempts} attempts"
                       " (element k applies to attempt k+1; the extra ones are never used)")
            for j, v in enumerate(values):
                if v <= 0:
                    rep.at((*apath, name, j), f"must be greater than 0, got {_num(v)}")


def _detectors(parts: MissionParts, data: dict[str, Any], regs: Registries, rep: _Report) -> None:
    """Detector names and parameters, read from the YAML so an invalid step is checked too."""
    steps_raw = data.get("steps")
    if not isinstance(steps_raw, list):
        return
    for i, raw_step in enumerate(steps_raw):
        step = parts.steps[i] if i < len(parts.steps) else None
        if not (isinstance(raw_step, dict) and isinstance(raw_step.get("tbranch"), dict)):
            continue
        det = raw_step["tbranch"].get("detector", DEFAULT_DETECTOR)
        if not (isinstance(det, dict) and len(det) == 1):
            continue  # the schema reports its shape
        (name, det_params), = det.items()
        path: PathT = ("steps", i, "tbranch", "detector", str(name))
        if str(name) in regs.detectors:
            rep.used.append(("detector", str(name), regs.detectors, path))
        cls = _lookup(regs.detectors, str(name), path, rep)
        if cls is None:
            continue
        fields = _validate_plugin(getattr(cls, "Params", None), det_params, path, rep)
        params = step_params(step) if isinstance(step, TBranchStep) else None
        adapt = params.retry.adapt if params is not None else None
        if adapt is not None and adapt.threshold_deg and fields is not None \
                and "threshold_deg" not in fields:
            rep.at(("steps", i, "tbranch", "retry", "adapt", "threshold_deg"),
                   f"detector '{name}' has no threshold_deg parameter to adapt")


def _lookup(reg: Registry, name: str, path: PathT, rep: _Report) -> Any:
    try:
        return reg.get(name)
    except PluginLoadError as exc:
        rep.at(path, f"{exc}; its parameters cannot be checked", key=True)
    except UnknownNameError as exc:
        rep.at(path, str(exc), key=True)
    return None


def _validate_plugin(model: Any, raw: Any, path: PathT, rep: _Report) -> list[str] | None:
    """Check ``raw`` with a plugin's pydantic model; the model's field names (None: no model)."""
    if not (isinstance(model, type) and issubclass(model, BaseModel)):
        return None
    try:
        model.model_validate({} if raw is None else raw)
    except ValidationError as exc:
        rep.items.extend(pydantic_errors(exc, raw, rep.positions, rep.file, prefix=path, root=model))
    return list(model.model_fields)


def _plugin_steps(data: dict[str, Any], parts: MissionParts, regs: Registries, rep: _Report) -> None:
    for i, step in enumerate(parts.steps):
        if not isinstance(step, PluginStep):
            continue
        kind = step_kind(step)
        path: PathT = ("steps", i, kind)
        if kind in BUILTIN_STEP_KINDS:  # pragma: no cover - the union takes these
            continue
        if kind not in regs.steps:
            known = sorted(set(regs.steps.names()) | set(BUILTIN_STEP_KINDS))
            rep.at(path, f"unknown step kind '{kind}'{suggest(kind, known)}; "
                   f"known: {', '.join(known)}", key=True)
            continue
        rep.used.append(("step kind", kind, regs.steps, path))
        cls = _lookup(regs.steps, kind, path, rep)
        if cls is not None:
            _validate_plugin(getattr(cls, "Params", None), step_params(step), path, rep)


def _plugin_backend(parts: MissionParts, regs: Registries, rep: _Report) -> None:
    backend = parts.backend
    if backend is None or backend.name in BUILTIN_BACKENDS:
        return
    name = backend.name
    path: PathT = ("backend", name)
    if name not in regs.backends:
        known = sorted(set(regs.backends.names()) | set(BUILTIN_BACKENDS))
        rep.at(path, f"unknown backend '{name}'{suggest(name, known)}; known: {', '.join(known)}",
               key=True)
        return
    rep.used.append(("backend", name, regs.backends, path))
    cls = _lookup(regs.backends, name, path, rep)
    if cls is not None:
        _validate_plugin(getattr(cls, "Options", None), backend.options, path, rep)


def _plugins(data: dict[str, Any], rep: _Report) -> None:
    """``plugins:`` names installed plugin distributions, and covers every plugin name the mission uses.

    Each entry is a distribution name (``airo-detector-example``, compared as
    pip does) that must be installed and provide entry points in an
    ``airo_mission.*`` group; nothing is imported. Every backend, step kind
    and detector the mission uses that comes from a distribution other than
    airo-mission must come from a listed plugin, so the file says what must
    be installed to run it.
    """
    installed = installed_plugins()
    known = sorted(installed.values())
    listed: set[str] = set()
    raw = data.get("plugins")
    if isinstance(raw, list):
        for i, item in enumerate(raw):
            if not isinstance(item, str):
                continue  # the schema reports it
            key = canonical_distribution(item)
            if key in installed:
                listed.add(key)
            elif key == PROJECT_DISTRIBUTION:
                rep.at(("plugins", i), f"'{item}' is airo-mission itself, not a plugin; remove it")
            else:
                rep.at(("plugins", i), f"plugin '{item}' is not installed{suggest(item, known)}: "
                       "plugins: lists installed distributions that provide airo_mission entry "
                       f"points; installed plugins: {', '.join(known) or 'none'}")
    for what, name, registry, path in rep.used:
        provider = registry.provider(name)
        if provider is None:
            continue  # registered in code (tests, embedding applications)
        key = canonical_distribution(provider)
        if key != PROJECT_DISTRIBUTION and key not in listed:
            rep.at(path, f"{what} '{name}' comes from plugin '{provider}'; add it to plugins: "
                   f"(plugins: [{provider}])", key=True)


def check_robot_and_plugins(
    parts: MissionParts,
    data: dict[str, Any],
    positions: PositionMap,
    file: str,
    registries: Registries | None = None,
) -> tuple[RobotParams | None, list[ErrorItem]]:
    """The robot the mission runs (None if it cannot be built) and every robot/plugin error."""
    regs = registries or default_registries()
    rep = _Report(file, data, positions)
    robot = _robot(parts, rep)
    if robot is not None:
        _limits(parts, robot, rep, data)
    _detectors(parts, data, regs, rep)
    _plugin_steps(data, parts, regs, rep)
    _plugin_backend(parts, regs, rep)
    _plugins(data, rep)
    return robot, rep.items
