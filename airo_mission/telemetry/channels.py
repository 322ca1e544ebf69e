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
from typing import Any

from airo_mission.engine.view import RunView, split_state
from airo_mission.telemetry.rows import ROW_FIELDS, ROW_FORMAT, TelemetryRow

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

#: The ``/telemetry`` JSON of a row as one format string, with telemetry.csv's own number formats
#: (:data:`~airo_mission.telemetry.rows.ROW_FORMAT`): run.mcap and the live Foxglove channel carry the
#: numbers the CSV holds, value for value (``export-log --format mcap`` rebuilds the same file from the
#: CSV), at a sixth of the cost of the shortest ``repr`` of every float that ``json`` writes. String
#: columns (``%s`` in the CSV) become JSON strings; NaN/inf become null after formatting.
_SPECS = ROW_FORMAT.rstrip("\n").split(",")
_STRING_INDEXES = tuple(i for i, spec in enumerate(_SPECS) if spec == "%s")
#: the string columns (state, mode): strings in the JSON schema as in the CSV
_STRING_COLUMNS = frozenset(ROW_FIELDS[i] for i in _STRING_INDEXES)


def _telemetry_schema() -> dict[str, Any]:
    props: dict[str, Any] = {}
    for name in ROW_FIELDS:
        props[name] = {"type": "string"} if name in _STRING_COLUMNS else {"type": ["number", "null"]}
    return {"title": "airo_mission.TelemetryRow", "type": "object", "properties": props,
            "required": list(ROW_FIELDS)}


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
    return {k: _finite(v) for k, v in zip(ROW_FIELDS, row, strict=True)}


_ROW_JSON = "{" + ",".join(f'"{c}":{spec}' for c, spec in zip(ROW_FIELDS, _SPECS, strict=True)) + "}"


#: JSON of the strings seen so far: a run has a few dozen states and modes, and ``json.dumps`` of each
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
    """The ``/telemetry`` message of a row as telemetry.csv writes it (once per tick, no dict built)."""
    values = list(row)
    for i in _STRING_INDEXES:
        values[i] = _json_string(str(values[i]))
    text = _ROW_JSON % tuple(values)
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
    """The ``/state`` message: the run's one fold (:class:`~airo_mission.engine.view.RunView`) as its state.

    ``event(record)`` folds the record and returns the state document when
    something in it changed (not only its time and place), else None; the
    same state a console, the live view and the summary read.
    """

    def __init__(self, kinds: list[str] | None = None) -> None:
        self.view = RunView(kinds, live=True)

    @property
    def kinds(self) -> list[str]:
        return self.view.kinds

    @property
    def current(self) -> dict[str, Any]:
        return self.view.current

    def event(self, e: dict[str, Any]) -> dict[str, Any] | None:
        before = self.view.current
        self.view.event(e)
        cur = self.view.current
        if cur is before:
            return None  # an event that does not change the state
        changed = any(cur[k] != before[k] for k in cur if k not in ("t_s", "distance_m"))
        return cur if changed else None


