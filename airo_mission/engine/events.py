"""The event stream of a run: every change a person would want to follow, with its schema.

Each event is one JSON object (one line of ``events.jsonl``) with ``event``
(its name), ``t_s`` (frame time) and ``distance_m`` (odometry) of the tick it
happened in, plus the fields :data:`EVENT_FIELDS` lists for its name. Extra
fields are allowed (a plugin step's own events, future additions); a missing
or mistyped listed field is a bug that :func:`check_event` reports. The same
objects go to every observer registered on the session (recorder, summary
reducer, checkpointer, live views), in the order they happened.

The failure of a state is an event named by its trigger (``missed_junction``,
``tracking_error``, ...) with ``state``, ``reason``, ``step``, ``attempt``:
those names come from the step kinds and are checked with
:data:`FAILURE_FIELDS`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

__all__ = [
    "EVENT_FIELDS",
    "FAILURE_FIELDS",
    "BASE_FIELDS",
    "check_event",
    "events_json_schema",
    "Observer",
]

#: JSON types, as the schema names them.
_NUM, _INT, _STR, _BOOL, _OBJ, _ARR = "number", "integer", "string", "boolean", "object", "array"
_OPT_NUM, _OPT_INT, _OPT_STR = ("number", "null"), ("integer", "null"), ("string", "null")

#: Fields every event has.
BASE_FIELDS: dict[str, Any] = {"event": _STR, "t_s": _OPT_NUM, "distance_m": _OPT_NUM}

#: name -> the fields it carries beyond BASE_FIELDS (a JSON type or a tuple of them).
EVENT_FIELDS: dict[str, dict[str, Any]] = {
    # the run
    "run_started": {
        "mission": _STR, "seed": _OPT_INT, "state": _STR, "backend": _STR, "mission_sha256": _STR,
        "steps": _ARR, "started_utc": _STR, "software_version": _STR,
    },
    "mission_started": {"entry_odometry_m": _NUM},
    "resumed": {
        "mission": _STR, "seed": _OPT_INT, "checkpoint": _INT, "step": _INT, "attempt": _INT,
        "t0_s": _NUM, "entry_odometry_m": _NUM, "rows": _INT, "reason": _STR,
    },
    "run_ended": {
        "result": _STR, "reason": _STR, "exit_code": _INT, "final_state": _STR, "ticks": _INT,
        "ended_utc": _STR,
    },
    # the state machine
    "transition": {"trigger": _STR, "from": _STR, "to": _STR, "reason": _STR},
    "step_entered": {"step": _INT, "kind": _STR, "attempt": _INT, "started_s": _NUM},
    "step_ended": {"step": _INT, "kind": _STR, "result": _STR, "reason": _STR, "attempts": _INT},
    "phase_entered": {"step": _INT, "phase": _STR},
    "phase_ended": {"step": _INT, "phase": _STR, "trigger": _STR, "reason": _STR},
    "attempt_started": {"step": _INT, "attempt": _INT},
    "attempt_ended": {"step": _INT, "attempt": _INT, "succeeded": _BOOL, "trigger": _STR, "reason": _STR},
    "retry": {"step": _INT, "failed_attempt": _INT, "next_attempt": _INT, "backoff_m": _NUM, "reason": _STR},
    "retries_exhausted": {"step": _INT, "attempts": _INT, "reason": _STR},
    "checkpoint": {"seq": _INT, "reason": _STR, "resume_step": _INT, "resume_attempt": _INT},
    # detection
    "detector_armed": {"step": _INT, "attempt": _INT, "detector": _STR, "params": _OBJ},
    # a map-aware approach (arm_window_m) left its arming window without a trigger
    "detector_disarmed": {"step": _INT, "attempt": _INT, "reason": _STR},
    "detection": {
        "step": _INT, "attempt": _INT, "detector": _STR, "statistic": _OPT_NUM, "delta_psi2_deg": _OPT_NUM,
    },
    # steps' own
    "inspection_started": {"label": _STR, "dwell_s": _NUM},
    "capture": {"step": _INT, "label": _STR, "capture": _STR, "ok": _BOOL, "files": _ARR, "message": _STR},
    "abort_return_started": {"target_m": _NUM},
    # faults and stops
    "fault": {"kind": _STR, "state": _STR, "reason": _STR},
    "interrupted": {"kind": _STR, "state": _STR, "reason": _STR},
    "frames_lost": {"error": _STR},
    "frames_resumed": {"ticks_without_frame": _INT},
    "command_resend_failed": {"error": _STR},
    "brake_send_failed": {"error": _STR},
    "safe_stop_failed": {"error": _STR},
    "recording_failed": {"error": _STR},
    # the operator
    "operator_command": {"command": _STR, "args": _OBJ, "source": _STR, "accepted": _BOOL, "reason": _STR},
    "operator_brake": {"kind": _STR, "state": _STR, "reason": _STR},
    "hold_timeout": {"kind": _STR, "state": _STR, "reason": _STR},
    "hold_started": {"reason": _STR},
    "hold_ended": {"held_s": _NUM},
    "jog_ended": {"target_m": _NUM, "arrived": _BOOL},
    # who commands: the control lock's hand-overs (operator/control.py); holder "" = nobody
    "control_changed": {"holder": _STR, "previous": _STR, "by": _STR},
}

#: The event of a failed state, named by its trigger (``missed_junction`` …).
FAILURE_FIELDS: dict[str, Any] = {"state": _STR, "reason": _STR, "step": _INT, "attempt": _INT}

_PY_TYPES: dict[str, tuple[type, ...]] = {
    _NUM: (int, float),
    _INT: (int,),
    _STR: (str,),
    _BOOL: (bool,),
    _OBJ: (dict,),
    _ARR: (list,),
    "null": (type(None),),
}


def _matches(value: Any, spec: Any) -> bool:
    kinds = spec if isinstance(spec, tuple) else (spec,)
    for kind in kinds:
        if kind in (_NUM, _INT) and isinstance(value, bool):
            continue
        if isinstance(value, _PY_TYPES[kind]):
            if kind == _NUM and isinstance(value, float) and not math.isfinite(value):
                return False  # events are JSON: NaN/inf are written as null
            return True
    return False


def check_event(record: Mapping[str, Any], *, failure_names: frozenset[str] = frozenset()) -> list[str]:
    """What is wrong with one event record (empty: it matches its schema).

    ``failure_names``: trigger names that are failure events of the run's
    step kinds (checked with FAILURE_FIELDS). Unknown names with the base
    fields are accepted: plugin steps report their own events.
    """
    problems = []
    fields = dict(BASE_FIELDS)
    name = record.get("event")
    if isinstance(name, str):
        if name in EVENT_FIELDS:
            fields.update(EVENT_FIELDS[name])
        elif name in failure_names:
            fields.update(FAILURE_FIELDS)
    for key, spec in fields.items():
        if key not in record:
            problems.append(f"{name}: missing '{key}'")
        elif not _matches(record[key], spec):
            problems.append(f"{name}: '{key}' = {record[key]!r} is not {spec}")
    return problems


def events_json_schema() -> dict[str, Any]:
    """A JSON Schema (draft 2020-12) of one line of ``events.jsonl``."""

    def props(fields: Mapping[str, Any]) -> dict[str, Any]:
        return {k: {"type": list(v) if isinstance(v, tuple) else v} for k, v in fields.items()}

    variants = []
    for name, fields in EVENT_FIELDS.items():
        every = {**BASE_FIELDS, **fields}
        variants.append(
            {
                "if": {"properties": {"event": {"const": name}}},
                "then": {"properties": props(every), "required": sorted(every)},
            }
        )
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "airo_mission events.jsonl line",
        "type": "object",
        "properties": props(BASE_FIELDS),
        "required": sorted(BASE_FIELDS),
        "allOf": variants,
    }


class Observer:
    """What a session's observers implement (all optional): rows and events as they happen.

    ``event(record)`` gets every event (a JSON-safe dict, shared: do not
    change it); ``row(row)`` every telemetry row
    (:class:`~airo_mission.telemetry.rows.TelemetryRow`). Both are called
    from the tick: keep them cheap, never block, and never call back into the
    runner (the session's ``command`` is the way back).
    """

    def event(self, record: dict[str, Any]) -> None:
        """One event."""

    def row(self, row: Any) -> None:
        """One telemetry row."""
