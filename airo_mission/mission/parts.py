"""From the parsed tree to the typed parts every semantic check reads: the one place that reads the tree.

Loading is one pass (issue 25 item 2): :mod:`.safe_yaml` builds the tree and
its one :class:`~.positions.PositionMap`; pydantic builds the :class:`Mission`;
then every check (limits, plugins, advice, feasibility) runs on
:class:`MissionParts` and asks the position map where to point. When the
mission does not validate, each part is validated on its own here, so one bad
field does not hide the rest; what a check still needs of a part the model
rejected (the numbers a rejected step gives, its detector as written, the
``plugins:`` entries that are names) is taken from the tree here, once, into
typed records. No check reads the raw dicts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel, TypeAdapter, ValidationError

from airo_mission.mission.model import (
    BUILTIN_STEP_KINDS,
    DEFAULT_DETECTOR,
    BackendSpec,
    ControlDefaults,
    Mission,
    Safety,
    Step,
    TBranchStep,
)
from airo_mission.robot.params import RobotParams

__all__ = ["MissionParts", "DetectorUse", "WrittenLimits", "WrittenPipe", "STEP_ADAPTER", "finite_number"]

STEP_ADAPTER: TypeAdapter[Any] = TypeAdapter(Step)


def finite_number(value: Any) -> float | None:
    """``value`` as a float if the file gave a finite number (booleans and strings are the schema's business)."""
    if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
        return float(value)
    return None


@dataclass(frozen=True)
class DetectorUse:
    """A T-branch step's detector: its name and its parameters (checked by the detector's own model)."""

    index: int
    name: str
    params: Any


@dataclass(frozen=True)
class WrittenLimits:
    """The limit-bearing numbers a schema-rejected built-in step still gives (None: not a finite number)."""

    kind: str
    speed_mps: float | None
    torque_nm: float | None
    alpha_deg: float | None
    beta_deg: float | None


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
    #: ``robot:`` names a robot file: its robot (None when the file is invalid, reported by the loader)
    robot_file: bool = False
    base_robot: RobotParams | None = None
    #: the backend's options validated by its registry class's ``Options`` (set by the checks)
    backend_options: Any = None
    #: every T-branch step's detector, valid step or not (the schema reports a detector of the wrong shape)
    detectors: list[DetectorUse] = field(default_factory=list)
    #: by step index: the numbers of a built-in step the schema rejected
    written_limits: dict[int, WrittenLimits] = field(default_factory=dict)
    #: (index, name) of each ``plugins:`` entry that is a name
    plugins: list[tuple[int, str]] = field(default_factory=list)
    #: ``pipe:`` is written as a name (the T-branch retries are anchored at the map's junctions)
    mapped: bool = False

    @classmethod
    def from_mission(cls, m: Mission) -> MissionParts:
        """A mission that validated: every part from the model."""
        detectors = [DetectorUse(i, str(name), params)
                     for i, step in enumerate(m.steps) if isinstance(step, TBranchStep)
                     for name, params in step.tbranch.detector.items()]
        return cls(m.robot, dict(m.robot_overrides), m.control, m.safety, m.backend,
                   list(m.steps), m.pipe, detectors=detectors, plugins=list(enumerate(m.plugins)),
                   mapped=m.pipe is not None)

    @classmethod
    def from_data(cls, data: dict[str, Any]) -> MissionParts:
        """A mission that did not validate: each part validated on its own, the rest as written."""

        def part(model: type[BaseModel], key: str, default: Any) -> Any:
            if key not in data:
                return default
            try:
                return model.model_validate(data[key])
            except ValidationError:
                return None

        steps_raw = data.get("steps")
        steps: list[BaseModel | None] = []
        written: dict[int, WrittenLimits] = {}
        if isinstance(steps_raw, list):
            for i, item in enumerate(steps_raw):
                try:
                    steps.append(STEP_ADAPTER.validate_python(item))
                except ValidationError:
                    steps.append(None)
                    limits = _written_limits(item)
                    if limits is not None:
                        written[i] = limits
        robot = data.get("robot", "airo-5.2")
        overrides = data.get("robot_overrides")
        pipe = data.get("pipe")
        names = data.get("plugins")
        return cls(
            robot if isinstance(robot, str) else None,
            overrides if isinstance(overrides, dict) else {},
            part(ControlDefaults, "control", ControlDefaults.model_validate({})),
            part(Safety, "safety", Safety.model_validate({})),
            part(BackendSpec, "backend", BackendSpec.model_validate({"sim": {}})),
            steps,
            pipe if isinstance(pipe, str) and pipe else None,
            detectors=_written_detectors(steps_raw),
            written_limits=written,
            plugins=[(i, item) for i, item in enumerate(names) if isinstance(item, str)]
            if isinstance(names, list) else [],
            mapped=isinstance(pipe, str),
        )


def _number(mapping: Any, key: str) -> float | None:
    return finite_number(mapping.get(key)) if isinstance(mapping, dict) else None


def _written_limits(entry: Any) -> WrittenLimits | None:
    """The numbers of a built-in step as written in the file (None: not a built-in step's mapping)."""
    if not isinstance(entry, dict) or len(entry) != 1:
        return None
    ((kind, fields),) = entry.items()
    if kind not in BUILTIN_STEP_KINDS or not isinstance(fields, dict):
        return None
    traj = fields.get("trajectory")
    return WrittenLimits(str(kind), _number(fields, "speed_mps"), _number(fields, "torque_nm"),
                         _number(traj, "alpha_deg"), _number(traj, "beta_deg"))


def _written_detectors(steps_raw: Any) -> list[DetectorUse]:
    """Each T-branch step's detector as written, so a step the schema rejected is checked too."""
    if not isinstance(steps_raw, list):
        return []
    out: list[DetectorUse] = []
    for i, raw_step in enumerate(steps_raw):
        if not (isinstance(raw_step, dict) and isinstance(raw_step.get("tbranch"), dict)):
            continue
        det = raw_step["tbranch"].get("detector", DEFAULT_DETECTOR)
        if isinstance(det, dict) and len(det) == 1:  # other shapes: the schema reports them
            (name, params), = det.items()
            out.append(DetectorUse(i, str(name), params))
    return out


@dataclass(frozen=True)
class WrittenPipe:
    """The numbers of a pipe file that its geometry checks judge, as written (the file may not validate)."""

    #: the inner diameter, if it is a number the schema accepts (0 < d <= 2 m)
    bore_m: float | None
    #: (segment index, centre-line radius) of each bend whose radius is a positive number
    bend_radii_m: tuple[tuple[int, float], ...] = ()

    @classmethod
    def from_data(cls, data: Any) -> WrittenPipe:
        bore = finite_number(data.get("inner_diameter_m")) if isinstance(data, dict) else None
        if bore is None or not 0 < bore <= 2.0:
            return cls(None)
        segments = data.get("segments")
        radii: list[tuple[int, float]] = []
        for i, seg in enumerate(segments if isinstance(segments, list) else ()):
            bend = seg.get("bend") if isinstance(seg, dict) and len(seg) == 1 else None
            radius = finite_number(bend.get("radius_m")) if isinstance(bend, dict) else None
            if radius is not None and radius > 0:
                radii.append((i, radius))
        return cls(bore, tuple(radii))
