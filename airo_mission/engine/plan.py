"""A mission resolved into step objects and machine data, before any robot is touched.

Everything that can be wrong with the configuration (unknown step kind or
detector, bad plugin parameters, detector parameters) fails here, as the
project's own errors, so no run directory or backend is created for a run
that cannot start.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ValidationError

from airo_mission.engine.compiler import MachineSpec, compile_spec
from airo_mission.engine.context import MissionContext
from airo_mission.engine.steps.base import StepBehaviour
from airo_mission.errors import ConfigError
from airo_mission.mission.loader import LoadedMission
from airo_mission.mission.model import step_kind, step_params
from airo_mission.registry import DETECTORS, STEPS, Registry

__all__ = ["Plan", "make_plan"]


@dataclass
class Plan:
    loaded: LoadedMission
    mission_ctx: MissionContext
    steps: list[StepBehaviour]
    kinds: list[str]
    spec: MachineSpec


def _params(cls: type[StepBehaviour], raw: Any, index: int, kind: str) -> Any:
    model: type[BaseModel] | None = getattr(cls, "Params", None)
    if model is None or isinstance(raw, model):
        return raw
    if isinstance(raw, BaseModel):  # a built-in kind's model handed to a replacement class
        raw = raw.model_dump()
    try:
        return model.model_validate(raw if raw is not None else {})
    except ValidationError as exc:
        msgs = "; ".join(
            f"{'.'.join(str(p) for p in e['loc']) or kind}: {e['msg']}" for e in exc.errors()
        )
        raise ConfigError(f"step {index} ({kind}): {msgs}") from None


def make_plan(
    loaded: LoadedMission,
    *,
    detector_override: dict[str, dict[str, Any]] | None = None,
    steps_registry: Registry | None = None,
    detectors_registry: Registry | None = None,
) -> Plan:
    """Resolve step kinds and detectors by name and compile the machine data."""
    if detector_override is not None and len(detector_override) != 1:
        raise ConfigError("a detector override names exactly one detector with its parameters")
    steps_reg = steps_registry or Registry(STEPS, "step")
    mission_ctx = MissionContext(
        mission=loaded.mission,
        robot=loaded.robot,
        pipe=loaded.pipe,
        detectors=detectors_registry or Registry(DETECTORS, "detector"),
        detector_override=detector_override,
    )
    steps: list[StepBehaviour] = []
    kinds: list[str] = []
    for i, step in enumerate(loaded.mission.steps):
        kind = step_kind(step)
        cls: type[StepBehaviour] = steps_reg.get(kind)
        steps.append(cls(_params(cls, step_params(step), i, kind), i, mission_ctx))
        kinds.append(kind)
    spec = compile_spec(
        [(k, type(s).spec) for k, s in zip(kinds, steps, strict=True)],
        on_abort=loaded.mission.on_abort,
    )
    return Plan(loaded, mission_ctx, steps, kinds, spec)
