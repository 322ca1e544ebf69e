"""The channels a run publishes (MCAP file, Foxglove live, web console): topics, JSON schemas, messages.

Three topics, the same everywhere so that a layout made for a live run opens
the run's file too: ``/telemetry`` (one message per tick: the
:class:`~airo_mission.telemetry.rows.TelemetryRow`, its field names as keys),
``/events`` (one per event, the ``events.jsonl`` object) and ``/state`` (one
on every change of where the run is: state, step, phase, attempt, held,
result). Message times are the engine's frame times (``t_s`` in ns): the
file's clock is the run's clock, as in ``telemetry.csv``. Non-finite numbers
become ``null`` (JSON has no NaN).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Any, ClassVar

from airo_mission.telemetry.rows import COLUMNS, TelemetryRow

__all__ = [
    "TELEMETRY_TOPIC",
    "EVENTS_TOPIC",
    "STATE_TOPIC",
    "TOPICS",
    "SCHEMAS",
    "row_message",
    "StateTracker",
    "time_ns",
    "encode",
    "row_json",
    "split_state",
]

TELEMETRY_TOPIC = "/telemetry"
EVENTS_TOPIC = "/events"
STATE_TOPIC = "/state"
TOPICS = (TELEMETRY_TOPIC, EVENTS_TOPIC, STATE_TOPIC)

_STRING_COLUMNS = frozenset({"state", "mode"})


def _telemetry_schema() -> dict[str, Any]:
    props: dict[str, Any] = {}
    for name in COLUMNS:
        props[name] = {"type": "string"} if name in _STRING_COLUMNS else {"type": ["number", "null"]}
    return {"title": "airo_mission.TelemetryRow", "type": "object", "properties": props,
            "required": list(COLUMNS)}


_EVENT_SCHEMA: dict[str, Any] = {
    "title": "airo_mission.Event",
    "type": "object",
    "properties": {
        "event": {"type": "string"},
        "t_s": {"type": ["number", "null"]},
        "distance_m": {"type": ["number", "null"]},
    },
    "required": ["event", "t_s", "distance_m"],
    "additionalProperties": True,
}

_STATE_FIELDS: dict[str, Any] = {
    "t_s": ["number", "null"],
    "distance_m": ["number", "null"],
    "state": "string",
    "step": ["integer", "null"],
    "kind": ["string", "null"],
    "phase": ["string", "null"],
    "attempt": "integer",
    "held": "boolean",
    "result": ["string", "null"],
}

_STATE_SCHEMA: dict[str, Any] = {
    "title": "airo_mission.State",
    "type": "object",
    "properties": {k: {"type": v} for k, v in _STATE_FIELDS.items()},
    "required": list(_STATE_FIELDS),
}

#: topic -> (schema name, JSON Schema)
SCHEMAS: dict[str, tuple[str, dict[str, Any]]] = {
    TELEMETRY_TOPIC: ("airo_mission.TelemetryRow", _telemetry_schema()),
    EVENTS_TOPIC: ("airo_mission.Event", _EVENT_SCHEMA),
    STATE_TOPIC: ("airo_mission.State", _STATE_SCHEMA),
}


def _finite(v: Any) -> Any:
    return v if not isinstance(v, float) or math.isfinite(v) else None


def row_message(row: TelemetryRow) -> dict[str, Any]:
    """The ``/telemetry`` message of one row (NaN/inf as null)."""
    return {k: _finite(v) for k, v in zip(COLUMNS, row, strict=True)}


#: The ``/telemetry`` JSON of a row as one format string: ``encode(row_message(row))`` at a quarter of the
#: cost (a float's ``%r`` is what ``json`` writes; NaN/inf become null after formatting).
_ROW_JSON = "{" + ",".join(f'"{c}":%s' if c in ("state", "mode") else f'"{c}":%r' for c in COLUMNS) + "}"


#: JSON of the state and mode strings seen so far: a run has a few dozen, and ``json.dumps`` of each
#: costs ~1.5 µs a tick (bounded: cleared past _MAX_STRINGS, so arbitrary strings cannot grow it)
_STRING_JSON: dict[str, str] = {}
_MAX_STRINGS = 4096


def _json_string(value: str) -> str:
    text = _STRING_JSON.get(value)
    if text is None:
        if len(_STRING_JSON) >= _MAX_STRINGS:
            _STRING_JSON.clear()
        text = _STRING_JSON[value] = json.dumps(value)
    return text


def row_json(row: TelemetryRow) -> bytes:
    """``encode(row_message(row))``, byte for byte, without building the dict (once per tick)."""
    text = _ROW_JSON % (row[0], _json_string(row[1]), _json_string(row[2]), *row[3:])
    if "nan" in text or "inf" in text:
        text = text.replace(":nan", ":null").replace(":inf", ":null").replace(":-inf", ":null")
    return text.encode("utf-8")


def time_ns(t_s: Any, default_ns: int = 0) -> int:
    """A frame time [s] as MCAP/Foxglove log time [ns] (never negative; ``default_ns`` for none)."""
    if t_s.__class__ is float:  # a frame's time, every tick: the same answer without the isinstance chain
        return int(round(t_s * 1e9)) if 0.0 <= t_s < math.inf else default_ns
    if isinstance(t_s, int | float) and not isinstance(t_s, bool) and math.isfinite(t_s) and t_s >= 0:
        return int(round(t_s * 1e9))
    return default_ns


def encode(message: dict[str, Any]) -> bytes:
    return json.dumps(message, separators=(",", ":"), allow_nan=False).encode("utf-8")


class StateTracker:
    """Folds events into the ``/state`` message: ``event(record)`` returns it when something changed."""

    def __init__(self, kinds: list[str] | None = None) -> None:
        self.kinds = list(kinds or [])
        self.current: dict[str, Any] = {"t_s": None, "distance_m": None, "state": "idle", "step": None,
                                        "kind": None, "phase": None, "attempt": 0, "held": False,
                                        "result": None}

    def event(self, e: dict[str, Any]) -> dict[str, Any] | None:
        name = e.get("event")
        if name == "run_started":
            self.kinds = [str(k) for k in e.get("steps") or self.kinds]
        change = self._CHANGES.get(name) if isinstance(name, str) else None
        if change is None:
            return None
        cur = dict(self.current)
        change(self, cur, e)
        cur["t_s"], cur["distance_m"] = _finite(e.get("t_s")), _finite(e.get("distance_m"))
        changed = any(cur[k] != self.current[k] for k in cur if k not in ("t_s", "distance_m"))
        self.current = cur
        return cur if changed else None

    # What each event changes in the /state message (one handler per event, in place on ``cur``).
    def _started(self, cur: dict[str, Any], e: dict[str, Any]) -> None:
        pass  # the step kinds are kept by event(); the state itself does not change

    def _transition(self, cur: dict[str, Any], e: dict[str, Any]) -> None:
        cur["state"] = str(e.get("to", cur["state"]))
        step, phase = split_state(cur["state"])
        cur["step"], cur["phase"] = step, phase
        cur["kind"] = self.kinds[step] if step is not None and 0 <= step < len(self.kinds) else None

    def _attempt(self, cur: dict[str, Any], e: dict[str, Any]) -> None:
        attempt = e.get("attempt")
        if isinstance(attempt, int):
            cur["attempt"] = attempt

    def _hold_started(self, cur: dict[str, Any], e: dict[str, Any]) -> None:
        cur["held"] = True

    def _hold_ended(self, cur: dict[str, Any], e: dict[str, Any]) -> None:
        cur["held"] = False

    def _ended(self, cur: dict[str, Any], e: dict[str, Any]) -> None:
        cur["result"] = e.get("result")
        cur["state"] = str(e.get("final_state", cur["state"]))
        cur["held"] = False

    _CHANGES: ClassVar[dict[str, Callable[[StateTracker, dict[str, Any], dict[str, Any]], None]]] = {
        "run_started": _started,
        "transition": _transition,
        "step_entered": _attempt,
        "attempt_started": _attempt,
        "hold_started": _hold_started,
        "hold_ended": _hold_ended,
        "run_ended": _ended,
    }


def split_state(state: str) -> tuple[int | None, str | None]:
    """``step1_approach`` -> (1, "approach"); ``completed`` -> (None, None)."""
    if not state.startswith("step"):
        return None, None
    head, _, phase = state[4:].partition("_")
    if not head.isdigit():
        return None, None
    return int(head), phase or None
