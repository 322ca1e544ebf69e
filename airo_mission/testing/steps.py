"""``check_step``: the conformance check of a step kind's behaviour (a plugin's or a built-in's).

What it checks, in this order:

1. **Shape**: the class is a :class:`~airo_mission.engine.steps.base.StepBehaviour`
   with a pydantic ``Params`` model, a non-empty ``kind`` and a ``StepSpec``
   whose internal transitions, retry phase and retryable failures name its
   own phases, and whose success trigger is not also a failure.
2. **Lifecycle**: ``enter(ctx)`` starts attempt 1 and reports it
   (``attempt_started``); each ``update(frame, ctx)`` returns a
   ``(Status, Command)``; a non-RUNNING status comes with an ``outcome``
   whose trigger the spec knows (from the current phase); internal
   triggers move to the phase the spec names (the checker enters it, as the
   state machine would); ``exit(ctx, status)`` reports ``attempt_ended``.
3. **Determinism**: two fresh instances fed the same frames give the same
   commands and outcomes.

Frames default to a straight pipe at the robot's resting posture, driving
forward at the mission's speed; pass ``frames`` to script a scenario.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from pydantic import BaseModel

from airo_mission.backends.base import Command, SensorFrame
from airo_mission.engine.context import MissionContext, TickContext
from airo_mission.engine.status import Outcome, Status
from airo_mission.engine.steps.base import StepBehaviour, StepSpec
from airo_mission.mission.loader import LoadedMission, load_mission_text
from airo_mission.registry import DETECTORS, Registry
from airo_mission.robot.geometry import straight_posture
from airo_mission.testing.backends import fail

__all__ = ["check_step", "straight_frames", "MINIMAL_MISSION"]

#: The mission a step is checked in when the caller gives none.
MINIMAL_MISSION = """\
version: 1
name: check-step
steps:
  - straight: {distance_m: 0.1}
"""


def straight_frames(loaded: LoadedMission, n: int = 200, speed_mps: float | None = None) -> list[SensorFrame]:
    """``n`` frames of a straight pipe: resting pots, odometry advancing at ``speed_mps``."""
    mission = loaded.mission
    posture = straight_posture(loaded.robot, mission.control.torque_nm)
    v = mission.control.speed_mps if speed_mps is None else speed_mps
    return [
        SensorFrame(
            t_s=0.05 * (k + 1), seq=k + 1, psi1_deg=posture.psi1_deg, psi2_deg=posture.psi2_deg,
            odometry_m=v * 0.05 * k, wheel_speed_mps=v, roll_deg=0.0,
        )
        for k in range(n)
    ]


def _check_shape(cls: Any) -> StepSpec:
    """The class-level part of the check (the module docstring's point 1), before any instance is made."""
    name = getattr(cls, "__name__", repr(cls))
    if not (isinstance(cls, type) and issubclass(cls, StepBehaviour)):
        raise fail(f"{name}", "a subclass of airo_mission.engine.steps.base.StepBehaviour", cls)
    params = getattr(cls, "Params", None)
    if not (isinstance(params, type) and issubclass(params, BaseModel)):
        raise fail(f"{name}.Params", "a pydantic model class", params)
    if not (isinstance(cls.kind, str) and cls.kind and cls.kind != "step"):
        raise fail(f"{name}.kind", "the step kind's registry name", cls.kind)
    spec = cls.spec
    if not isinstance(spec, StepSpec):
        raise fail(f"{name}.spec", "a StepSpec", spec)
    _check_spec_phases(spec, name)
    return spec


def _check_spec_phases(spec: StepSpec, name: str) -> None:
    """A StepSpec must name only its own phases, so the state machine cannot be sent to a phase that does not exist.

    Split out of :func:`_check_shape` to keep each function short enough to read.
    """
    phases = set(spec.phases)
    for trigger, src, dst in spec.internal:
        if src not in phases or dst not in phases:
            raise fail(f"{name}.spec.internal {trigger}", f"phases among {sorted(phases)}", (src, dst))
    if spec.retryable:
        if spec.retry_phase not in phases:
            raise fail(f"{name}.spec.retry_phase", f"one of its phases {sorted(phases)}", spec.retry_phase)
        bad = [src for _, src in spec.retryable if src not in phases]
        if bad:
            raise fail(f"{name}.spec.retryable", f"source phases among {sorted(phases)}", bad)
    if spec.success in spec.failures:
        raise fail(f"{name}.spec.success", "a trigger that is not also a failure", spec.success)


def _known_triggers(spec: StepSpec, phase: str | None) -> dict[str, str | None]:
    """trigger → the phase it leads to (None: it ends the step) from ``phase``."""
    known: dict[str, str | None] = {spec.success: None, **{f: None for f in spec.failures}}
    for trigger, src in spec.retryable:
        if src == phase:
            known[trigger] = None
    for trigger, src, dst in spec.internal:
        if src == phase:
            known[trigger] = dst
    return known


def _start(
    cls: type[StepBehaviour], params: Any, mission_ctx: MissionContext
) -> tuple[StepBehaviour, TickContext, list[dict[str, Any]]]:
    """Make and enter a fresh instance as the engine does, checking that attempt 1 starts and is reported.

    Returns the step, its tick context and the list its events are collected into.
    """
    events: list[dict[str, Any]] = []
    ctx = TickContext(emit=lambda name, data: events.append({"event": name, **data}))
    step = cls(params, 0, mission_ctx)
    name = cls.__name__
    if events:
        raise fail(f"{name}.__init__", "configuration only (no events)", events)
    step.enter(ctx)
    if step.attempt != 1 or not any(e["event"] == "attempt_started" for e in events):
        raise fail(f"{name}.enter()", "attempt 1 started and reported (attempt_started)", step.attempt)
    spec = cls.spec
    if spec.phases:
        step.enter_phase(spec.phases[0], ctx)
    return step, ctx, events


def _checked_update(step: StepBehaviour, frame: SensorFrame, ctx: TickContext, name: str) -> tuple[Status, Command]:
    """One tick: ``update()`` must return a ``(Status, Command)`` the engine can unpack."""
    ctx.t_s, ctx.odometry_m = frame.t_s, frame.odometry_m
    result = step.update(frame, ctx)
    if not (isinstance(result, tuple) and len(result) == 2 and isinstance(result[0], Status)
            and isinstance(result[1], Command)):
        raise fail(f"{name}.update()", "a (Status, Command) tuple", result)
    return result


def _checked_outcome(step: StepBehaviour, spec: StepSpec, status: Status, name: str) -> tuple[Outcome, str | None]:
    """A non-RUNNING status needs an outcome whose trigger the spec knows from the current phase.

    Returns the outcome and the phase its trigger leads to (None: it ends the step).
    """
    outcome = step.outcome
    if not isinstance(outcome, Outcome):
        raise fail(f"{name}.outcome after {status.name}", "an Outcome naming the trigger", outcome)
    known = _known_triggers(spec, step.phase)
    if outcome.event not in known:
        raise fail(f"{name}: trigger from phase {step.phase}", f"one of {sorted(known)}", outcome.event)
    return outcome, known[outcome.event]


def _drive(
    cls: type[StepBehaviour], params: Any, mission_ctx: MissionContext, frames: Sequence[SensorFrame]
) -> tuple[list[tuple[Any, ...]], list[dict[str, Any]]]:
    """Run one fresh instance through ``frames`` (the lifecycle check); returns its trace and events."""
    step, ctx, events = _start(cls, params, mission_ctx)
    name = cls.__name__
    spec = cls.spec
    trace: list[tuple[Any, ...]] = []
    status = Status.RUNNING
    for frame in frames:
        status, command = _checked_update(step, frame, ctx, name)
        trace.append((frame.t_s, status.name, command))
        if status is Status.RUNNING:
            continue
        outcome, nxt = _checked_outcome(step, spec, status, name)
        trace.append(("outcome", outcome.event, outcome.status.name))
        if nxt is None:
            break
        step.enter_phase(nxt, ctx)
    before = len(events)
    step.exit(ctx, status if status is not Status.RUNNING else Status.FAILURE)
    if not any(e["event"] == "attempt_ended" for e in events[before:]):
        raise fail(f"{name}.exit()", "the last attempt reported as ended (attempt_ended)", events[before:])
    return trace, events


def check_step(
    cls: type[StepBehaviour],
    params: Any,
    *,
    mission: LoadedMission | None = None,
    frames: Sequence[SensorFrame] | None = None,
) -> dict[str, Any]:
    """Check a step kind (see the module docstring); AssertionError says what is wrong.

    ``params``: the step's parameters (a mapping or its ``Params`` instance).
    Returns ``{"ticks": n, "outcomes": [trigger, ...], "events": [name, ...]}``
    for the frames given.
    """
    _check_shape(cls)
    loaded = mission or load_mission_text(MINIMAL_MISSION, "<check_step>")
    if not isinstance(params, cls.Params):
        params = cls.Params.model_validate(params)
    mission_ctx = MissionContext(loaded.mission, loaded.robot, loaded.pipe, Registry(DETECTORS, "detector"))
    frames = list(frames) if frames is not None else straight_frames(loaded)
    first, events = _drive(cls, params, mission_ctx, frames)
    second, _ = _drive(cls, params, mission_ctx, frames)
    if first != second:
        k = next(i for i, (a, b) in enumerate(zip(first, second, strict=False)) if a != b)
        raise AssertionError(
            f"{cls.__name__}: not deterministic: two fresh instances fed the same frames differ at entry {k}: "
            f"{first[k]} != {second[k]}"
        )
    return {
        "ticks": sum(1 for t in first if t[0] != "outcome"),
        "outcomes": [t[1] for t in first if t[0] == "outcome"],
        "events": [e["event"] for e in events],
    }
