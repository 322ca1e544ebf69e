"""The event types of a run: one frozen dataclass per event name, each field with its unit.

The catalogue behind :mod:`airo_mission.engine.events` (which checks, parses
and writes the schema of records; import the types from there). A field's
metadata gives its ``unit`` (``""``: none), its JSON ``key`` when that is not
a Python name (``from``, ``to``), whether a record may omit it
(``optional``: later additions such as ``run_id``, ``code``), and a ``doc``.
Frozen with slots: construction stays cheap, and nobody changes an event
that every observer shares.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

__all__ = ["Event", "FailureEvent", "OtherEvent", "EVENT_TYPES", "event_fields", "unit_of"]



def _f(unit: str = "", *, key: str = "", optional: bool = False, doc: str = "") -> Any:
    """A field with its unit (``""``: none), its JSON key when not its name, whether records may omit it."""
    meta = {"unit": unit, "key": key, "optional": optional, "doc": doc}
    return field(default=None, metadata=meta) if optional else field(metadata=meta)


@dataclass(frozen=True, slots=True, kw_only=True)
class Event:
    """What every record has. ``extra``: fields beyond the type's, kept as they came."""

    name: ClassVar[str] = ""
    t_s: float | None = _f("s", doc="frame time of the tick")
    distance_m: float | None = _f("m", doc="odometry at the tick")
    run_id: str | None = _f(optional=True, doc="the run's id (format 2)")
    segment: int | None = _f(optional=True, doc="0 for the first segment, +1 per resume (format 2)")
    extra: Mapping[str, Any] = field(default_factory=dict, metadata={"internal": True})

    @property
    def event(self) -> str:
        return self.name

    def to_dict(self) -> dict[str, Any]:
        """The JSON form: the record this event was parsed from (or will be written as)."""
        out: dict[str, Any] = {"event": self.event}
        for f in event_fields(type(self)):
            value = getattr(self, f.name)
            if value is None and f.metadata["optional"]:
                continue
            out[f.metadata["key"] or f.name] = value
        out.update(self.extra)
        return out


def event_fields(cls: type) -> tuple[dataclasses.Field[Any], ...]:
    """The JSON fields of an event type (not ``extra`` nor the internal name of a failure or other event)."""
    cached = _FIELDS_CACHE.get(cls)
    if cached is None:
        cached = tuple(f for f in dataclasses.fields(cls) if not f.metadata.get("internal") and f.name != "event")
        _FIELDS_CACHE[cls] = cached
    return cached


_FIELDS_CACHE: dict[type, tuple[dataclasses.Field[Any], ...]] = {}
EVENT_TYPES: dict[str, type[Event]] = {}


def _event(name: str) -> Any:
    def register(cls: type[Event]) -> type[Event]:
        cls.name = name
        EVENT_TYPES[name] = cls
        return cls

    return register


# ---------------------------------------------------------------------------- the run
@_event("run_started")
@dataclass(frozen=True, slots=True, kw_only=True)
class RunStarted(Event):
    mission: str = _f()
    seed: int | None = _f()
    state: str = _f()
    backend: str = _f()
    mission_sha256: str = _f()
    steps: list[Any] = _f(doc="the kind of every step, in order")
    started_utc: str = _f("ISO 8601 UTC")
    software_version: str = _f()
    job: dict[str, Any] | None = _f(optional=True)
    robot: dict[str, Any] | None = _f(optional=True)
    events_format: int | None = _f(optional=True, doc="EVENTS_FORMAT of the writer (absent: 1)")


@_event("mission_started")
@dataclass(frozen=True, slots=True, kw_only=True)
class MissionStarted(Event):
    entry_odometry_m: float = _f("m")


@_event("resumed")
@dataclass(frozen=True, slots=True, kw_only=True)
class Resumed(Event):
    mission: str = _f()
    seed: int | None = _f()
    checkpoint: int = _f(doc="sequence number of the checkpoint resumed from")
    step: int = _f()
    attempt: int = _f()
    t0_s: float = _f("s")
    entry_odometry_m: float = _f("m")
    rows: int = _f(doc="telemetry rows kept")
    reason: str = _f()


@_event("run_ended")
@dataclass(frozen=True, slots=True, kw_only=True)
class RunEnded(Event):
    result: str = _f()
    reason: str = _f()
    exit_code: int = _f()
    final_state: str = _f()
    ticks: int = _f()
    ended_utc: str = _f("ISO 8601 UTC")


# ---------------------------------------------------------------------------- the state machine
@_event("transition")
@dataclass(frozen=True, slots=True, kw_only=True)
class Transition(Event):
    trigger: str = _f()
    source: str = _f(key="from")
    dest: str = _f(key="to")
    reason: str = _f()


@_event("step_entered")
@dataclass(frozen=True, slots=True, kw_only=True)
class StepEntered(Event):
    step: int = _f()
    kind: str = _f()
    attempt: int = _f()
    started_s: float = _f("s")


@_event("step_ended")
@dataclass(frozen=True, slots=True, kw_only=True)
class StepEnded(Event):
    step: int = _f()
    kind: str = _f()
    result: str = _f()
    reason: str = _f()
    attempts: int = _f()


@_event("phase_entered")
@dataclass(frozen=True, slots=True, kw_only=True)
class PhaseEntered(Event):
    step: int = _f()
    phase: str = _f()


@_event("phase_ended")
@dataclass(frozen=True, slots=True, kw_only=True)
class PhaseEnded(Event):
    step: int = _f()
    phase: str = _f()
    trigger: str = _f()
    reason: str = _f()


@_event("attempt_started")
@dataclass(frozen=True, slots=True, kw_only=True)
class AttemptStarted(Event):
    step: int = _f()
    attempt: int = _f()


@_event("attempt_ended")
@dataclass(frozen=True, slots=True, kw_only=True)
class AttemptEnded(Event):
    step: int = _f()
    attempt: int = _f()
    succeeded: bool = _f()
    trigger: str = _f()
    reason: str = _f()


@_event("retry")
@dataclass(frozen=True, slots=True, kw_only=True)
class Retry(Event):
    step: int = _f()
    failed_attempt: int = _f()
    next_attempt: int = _f()
    backoff_m: float = _f("m")
    reason: str = _f()


@_event("retries_exhausted")
@dataclass(frozen=True, slots=True, kw_only=True)
class RetriesExhausted(Event):
    step: int = _f()
    attempts: int = _f()
    reason: str = _f()


@_event("checkpoint")
@dataclass(frozen=True, slots=True, kw_only=True)
class Checkpoint(Event):
    seq: int = _f()
    reason: str = _f()
    resume_step: int = _f()
    resume_attempt: int = _f()
    tick: int | None = _f(optional=True)
    step_state: dict[str, Any] | None = _f(optional=True, doc="the resume step's own state (its kind's JSON: a "
                                           "T-branch's search window, back-off target); a resume goes on with it")


# ---------------------------------------------------------------------------- detection
@_event("detector_armed")
@dataclass(frozen=True, slots=True, kw_only=True)
class DetectorArmed(Event):
    step: int = _f()
    attempt: int = _f()
    detector: str = _f()
    params: dict[str, Any] = _f(doc="the detector's parameters for this attempt, in their own units")


@_event("detector_disarmed")
@dataclass(frozen=True, slots=True, kw_only=True)
class DetectorDisarmed(Event):
    """A map-aware approach left its arming window without a trigger."""

    step: int = _f()
    attempt: int = _f()
    reason: str = _f()


@_event("detection")
@dataclass(frozen=True, slots=True, kw_only=True)
class Detection(Event):
    step: int = _f()
    attempt: int = _f()
    detector: str = _f()
    statistic: float | None = _f("the detector's own (deg or sigma)")
    delta_psi2_deg: float | None = _f("deg")


# ---------------------------------------------------------------------------- steps' own
@_event("inspection_started")
@dataclass(frozen=True, slots=True, kw_only=True)
class InspectionStarted(Event):
    label: str = _f()
    dwell_s: float = _f("s")
    code: str | None = _f(optional=True, doc="observation code (EN 13508-2, PACP)")
    note: str | None = _f(optional=True, doc="free text for the inspection record")


@_event("capture")
@dataclass(frozen=True, slots=True, kw_only=True)
class Capture(Event):
    step: int = _f()
    label: str = _f()
    capture: str = _f()
    ok: bool = _f()
    files: list[Any] = _f()
    message: str = _f()


@_event("abort_return_started")
@dataclass(frozen=True, slots=True, kw_only=True)
class AbortReturnStarted(Event):
    target_m: float = _f("m")


# ---------------------------------------------------------------------------- faults and stops
@dataclass(frozen=True, slots=True, kw_only=True)
class _Stop(Event):
    kind: str = _f()
    state: str = _f()
    reason: str = _f()


@dataclass(frozen=True, slots=True, kw_only=True)
class _Error(Event):
    error: str = _f()


for _name in ("fault", "interrupted", "operator_brake", "hold_timeout"):
    _event(_name)(type(_name.title().replace("_", ""), (_Stop,), {"__slots__": (), "__module__": __name__}))
for _name in ("frames_lost", "command_resend_failed", "brake_send_failed", "safe_stop_failed", "recording_failed"):
    _event(_name)(type(_name.title().replace("_", ""), (_Error,), {"__slots__": (), "__module__": __name__}))


@_event("frames_resumed")
@dataclass(frozen=True, slots=True, kw_only=True)
class FramesResumed(Event):
    ticks_without_frame: int = _f()


# ---------------------------------------------------------------------------- the operator
@_event("operator_command")
@dataclass(frozen=True, slots=True, kw_only=True)
class OperatorCommand(Event):
    command: str = _f()
    args: dict[str, Any] = _f()
    source: str = _f()
    accepted: bool = _f()
    reason: str = _f()
    step: int | None = _f(optional=True)


@_event("operator_command_dropped")
@dataclass(frozen=True, slots=True, kw_only=True)
class OperatorCommandDropped(Event):
    """An accepted command that waited for its phase's end and could not be carried out then."""

    command: str = _f()
    reason: str = _f()


@_event("hold_started")
@dataclass(frozen=True, slots=True, kw_only=True)
class HoldStarted(Event):
    reason: str = _f()


@_event("hold_ended")
@dataclass(frozen=True, slots=True, kw_only=True)
class HoldEnded(Event):
    held_s: float = _f("s")


@_event("jog_ended")
@dataclass(frozen=True, slots=True, kw_only=True)
class JogEnded(Event):
    target_m: float = _f("m")
    arrived: bool = _f()


@_event("control_changed")
@dataclass(frozen=True, slots=True, kw_only=True)
class ControlChanged(Event):
    """The control lock's holder changed (operator/control.py); "" = nobody."""

    holder: str = _f()
    previous: str = _f()
    by: str = _f(doc="first command, take, hand-over or release")


# ---------------------------------------------------------------------------- not listed by name
@dataclass(frozen=True, slots=True, kw_only=True)
class FailureEvent(Event):
    """The failure of a state, named by its trigger (``missed_junction`` ...): the step kinds' names."""

    trigger: str = field(metadata={"internal": True})
    state: str = _f()
    reason: str = _f()
    step: int = _f()
    attempt: int = _f()

    @property
    def event(self) -> str:
        return self.trigger


@dataclass(frozen=True, slots=True, kw_only=True)
class OtherEvent(Event):
    """An event of a name this module does not list (a plugin step's own): the base fields and ``extra``."""

    other: str = field(metadata={"internal": True})

    @property
    def event(self) -> str:
        return self.other


def unit_of(cls: type[Event], name: str) -> str:
    """The unit of field ``name`` of ``cls`` (``""``: none)."""
    return next(str(f.metadata["unit"]) for f in dataclasses.fields(cls) if f.name == name)
