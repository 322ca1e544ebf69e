"""Checks that need the robot profile or the plugin registries, each error at its line.

The robot profile is built here (with its ``robot_overrides``), then its
limits are checked by :mod:`.limits`. Detector and plugin step parameters,
and every backend's options (built-in or plugin), are checked by the class's
own pydantic model (its ``Params`` / ``Options`` class attribute), found
through the registries.
These checks also run on the parts of a mission that did validate when other
parts did not, so one pass reports every error of the file.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ValidationError

from airo_mission.detection.base import supports_budget
from airo_mission.errors import ErrorItem, UnknownNameError
from airo_mission.mission.backend_options import options_model, options_source, validated_options
from airo_mission.mission.limits import check_limits
from airo_mission.mission.limits import fmt_number as _num
from airo_mission.mission.model import (
    BUILTIN_STEP_KINDS,
    THRESHOLD_FIELDS,
    PluginStep,
    TBranchParams,
    TBranchStep,
    step_kind,
    step_params,
)
from airo_mission.mission.parts import STEP_ADAPTER, MissionParts, finite_number
from airo_mission.mission.positions import PathT, PositionMap, dotted, pydantic_errors
from airo_mission.mission.registries import Registries, default_registries, installed_plugins
from airo_mission.mission.timing import default_mission_timeout_s, route_planned_s
from airo_mission.names import suggest
from airo_mission.registry import (
    PROJECT_DISTRIBUTION,
    PluginLoadError,
    Registry,
    canonical_distribution,
)
from airo_mission.robot.params import PROFILES, RobotParams

__all__ = ["Registries", "MissionParts", "check_robot_and_plugins", "STEP_ADAPTER"]

class _Report:
    def __init__(self, file: str, positions: PositionMap,
                 hints: dict[PathT, tuple[str, str]] | None = None, skip: set[PathT] | None = None) -> None:
        self.file, self.positions = file, positions
        #: the YAML reader's hints (a YAML 1.1 number, ...) and the paths it already reported
        self.hints, self.skip = hints, skip
        self.items: list[ErrorItem] = []
        #: (what, name, registry, path) of every backend, step kind and detector found in a registry
        self.used: list[tuple[str, str, Registry, PathT]] = []

    def at(self, path: PathT, message: str, *, key: bool = False) -> None:
        if key:
            line, col = self.positions.of_key(path)
        else:
            line, col = self.positions.best(path)
        self.items.append(ErrorItem(self.file, line, col, dotted(path), message))


def _robot(parts: MissionParts, rep: _Report) -> RobotParams | None:
    if parts.robot is None or (parts.robot_file and parts.base_robot is None):
        return None
    known_profile = parts.robot in PROFILES or parts.base_robot is not None
    if not known_profile:
        rep.at(("robot",), f"unknown robot profile '{parts.robot}'{suggest(parts.robot, PROFILES)};"
               f" known: {', '.join(sorted(PROFILES))}")
    base = parts.base_robot or PROFILES.get(parts.robot, PROFILES["airo-5.2"])
    names = set(RobotParams.model_fields) - {"name"}
    good: dict[str, float] = {}
    for key, value in parts.overrides.items():
        path = ("robot_overrides", key)
        if key not in names:
            rep.at(path, f"unknown robot parameter '{key}'{suggest(str(key), names)}", key=True)
        elif (number := finite_number(value)) is not None:
            good[key] = number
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


def _detectors(parts: MissionParts, regs: Registries, rep: _Report) -> None:
    """Detector names and parameters of every T-branch step, valid or not (mission/parts.py)."""
    for use in parts.detectors:
        i, name = use.index, use.name
        step = parts.steps[i] if i < len(parts.steps) else None
        path: PathT = ("steps", i, "tbranch", "detector", name)
        if name in regs.detectors:
            rep.used.append(("detector", name, regs.detectors, path))
        cls = _lookup(regs.detectors, name, path, rep)
        if cls is None:
            continue
        fields = _validate_plugin(getattr(cls, "Params", None), use.params, path, rep)
        params = step_params(step) if isinstance(step, TBranchStep) else None
        adapt = params.retry.adapt if params is not None else None
        if adapt is None or fields is None:
            continue
        for field_name in THRESHOLD_FIELDS:
            if getattr(adapt, field_name) and field_name not in fields:
                rep.at(("steps", i, "tbranch", "retry", "adapt", field_name),
                       f"detector '{name}' has no {field_name} parameter to adapt")


def _map_aware(parts: MissionParts, regs: Registries, rep: _Report) -> None:
    """``arm_window_m`` needs the pipe map; the approach speed and the budget need the window."""
    for i, step in enumerate(parts.steps):
        if not isinstance(step, TBranchStep):
            continue
        p, base = step.tbranch, ("steps", i, "tbranch")
        if p.arm_window_m is not None and parts.pipe is None:
            rep.at((*base, "arm_window_m"), "arm_window_m needs a pipe map (pipe:): the window is placed "
                   "around the junction the map expects")
        for name in ("approach_speed_mps", "false_trigger_budget"):
            if getattr(p, name) is not None and p.arm_window_m is None:
                rep.at((*base, name), f"{name} needs arm_window_m: it applies inside the arming window")
        if p.false_trigger_budget is not None:
            _budget_threshold(p, base, regs, rep)


def _budget_threshold(tbranch: TBranchParams, base: PathT, regs: Registries, rep: _Report) -> None:
    """A false-trigger budget sets the detector's threshold: nothing else may, and the detector must support it.

    Split from ``_map_aware`` for its complexity; called only when the budget is given.
    """
    adapted = [f for f in THRESHOLD_FIELDS if tbranch.retry.adapt is not None and getattr(tbranch.retry.adapt, f)]
    if adapted:
        rep.at((*base, "false_trigger_budget"), f"false_trigger_budget and retry.adapt.{adapted[0]} both "
               "set the detector's threshold; give one of them")
    (name, _), = tbranch.detector.items()
    cls = regs.detectors.get(name) if name in regs.detectors else None
    if cls is not None and not supports_budget(cls):
        rep.at((*base, "false_trigger_budget"), f"detector '{name}' cannot set its threshold from a "
               "false-trigger budget; give its threshold instead")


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
        rep.items.extend(pydantic_errors(exc, raw, rep.positions, rep.file, prefix=path, root=model,
                                         hints=rep.hints, skip=rep.skip))
    return list(model.model_fields)


def _plugin_steps(parts: MissionParts, regs: Registries, rep: _Report) -> None:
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


def _backend(parts: MissionParts, regs: Registries, rep: _Report) -> None:
    """The backend by its registry name, its options by the class's ``Options`` model (built-in or plugin)."""
    backend = parts.backend
    if backend is None:
        return
    name = backend.name
    path: PathT = ("backend", name)
    if name not in regs.backends:
        known = regs.backends.names()
        rep.at(path, f"unknown backend '{name}'{suggest(name, known)}; known: {', '.join(known)}",
               key=True)
        return
    rep.used.append(("backend", name, regs.backends, path))
    holder = _options_holder(name, regs, path, rep)
    if holder is None:
        return
    raw = backend.options
    if isinstance(raw, BaseModel):
        raw = raw.model_dump()
    try:
        parts.backend_options = validated_options(holder, raw)
    except ValidationError as exc:
        rep.items.extend(pydantic_errors(exc, raw, rep.positions, rep.file, prefix=path,
                                         root=options_model(holder), hints=rep.hints, skip=rep.skip))


def _options_holder(name: str, regs: Registries, path: PathT, rep: _Report) -> Any:
    """What validates backend ``name``'s options (mission/backend_options.py, ``options_source``)."""
    try:
        return options_source(name, regs.backends, regs.backend_options)
    except PluginLoadError as exc:
        rep.at(path, f"{exc}; its parameters cannot be checked", key=True)
    except UnknownNameError as exc:
        rep.at(path, str(exc), key=True)
    return None


def _route_time(parts: MissionParts, rep: _Report) -> None:
    """A written ``mission_timeout_s`` shorter than the route's planned time aborts every run that goes well."""
    safety, control = parts.safety, parts.control
    if safety is None or control is None or "mission_timeout_s" not in safety.model_fields_set:
        return
    if not parts.steps or any(step is None for step in parts.steps):
        return  # the route is not known in full: its steps' own errors come first
    steps = [(step_kind(step), step_params(step)) for step in parts.steps if step is not None]
    planned = route_planned_s(steps, control.speed_mps)
    written = safety.mission_timeout_s
    if written < planned:
        rep.at(("safety", "mission_timeout_s"),
               f"mission_timeout_s {_num(written)} s is shorter than the route's planned time of "
               f"{planned:.0f} s (its steps at their speeds, first attempts): every run would abort; "
               f"write at least {default_mission_timeout_s(planned):.0f} (1.5 x the planned time), "
               "or leave it out to get that")


def _plugins(parts: MissionParts, rep: _Report) -> None:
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
    for i, item in parts.plugins:  # entries that are not names: the schema reports them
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
    positions: PositionMap,
    file: str,
    registries: Registries | None = None,
    *,
    hints: dict[PathT, tuple[str, str]] | None = None,
    skip: set[PathT] | None = None,
) -> tuple[RobotParams | None, list[ErrorItem]]:
    """The robot the mission runs (None if it cannot be built) and every robot/plugin error.

    Sets ``parts.backend_options`` to the backend's validated options when they are valid.
    """
    regs = registries or default_registries()
    rep = _Report(file, positions, hints, skip)
    robot = _robot(parts, rep)
    if robot is not None:
        check_limits(parts.control, parts.safety, parts.steps, parts.written_limits, robot, rep)
    _detectors(parts, regs, rep)
    _map_aware(parts, regs, rep)
    _plugin_steps(parts, regs, rep)
    _backend(parts, regs, rep)
    _route_time(parts, rep)
    _plugins(parts, rep)
    return robot, rep.items
