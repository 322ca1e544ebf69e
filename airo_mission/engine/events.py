"""The event stream of a run: frozen, typed events with their units, and the schema of ``events.jsonl``.

Each event is one JSON object (one line of ``events.jsonl``) with ``event``
(its name), ``t_s`` (frame time [s]) and ``distance_m`` (odometry [m]) of the
tick it happened in, optionally ``run_id`` and ``segment`` (which run, which
segment of it: 0, then +1 per resume), plus its own fields. Each name is one
frozen dataclass (``engine/event_types.py``, :data:`EVENT_TYPES`), its fields typed and their
units in the field's metadata; :func:`parse_event` turns a record into its
type (a :class:`FailureEvent` for a state's failure named by its trigger,
an :class:`OtherEvent` for a plugin's own) and :meth:`Event.to_dict` back
into the JSON form, unchanged. Extra fields are kept (``extra``): future
additions and plugins. The emission sites write dicts (cheap in the tick);
:data:`EVENT_FIELDS` and :func:`check_event` (derived from the types) check
them, and every record of a real run parses into its type (tested).

:func:`events_json_schema` is the versioned JSON Schema of one line
(``schema/events.schema.json``, :data:`EVENTS_FORMAT`); a test keeps the
checked-in file equal to it. The same objects go to every observer
registered on the session (recorder, summary reducer, checkpointer, live
views), in the order they happened.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from collections.abc import Mapping
from typing import Any

from airo_mission.engine.event_types import (
    EVENT_TYPES,
    Event,
    FailureEvent,
    OtherEvent,
    event_fields,
    unit_of,
)

__all__ = [
    "EVENT_FIELDS", "FAILURE_FIELDS", "BASE_FIELDS", "EVENT_TYPES", "EVENTS_FORMAT", "Event", "FailureEvent",
    "OtherEvent", "check_event", "parse_event", "events_json_schema", "schema_text", "unit_of", "Observer",
]

#: The version of the events format (``run_started.events_format``; a file without it is format 1).
#: 2: ``run_id`` and ``segment`` on every record, ``events_format`` on ``run_started``.
EVENTS_FORMAT = 2

#: JSON types, as the schema names them.
_NUM, _INT, _STR, _BOOL, _OBJ, _ARR = "number", "integer", "string", "boolean", "object", "array"
#: Python annotation (as written in event_types.py) -> JSON type(s)
_JSON_OF = {
    "float": _NUM, "int": _INT, "str": _STR, "bool": _BOOL, "dict[str, Any]": _OBJ, "list[Any]": _ARR,
    "float | None": (_NUM, "null"), "int | None": (_INT, "null"), "str | None": (_STR, "null"),
    "dict[str, Any] | None": (_OBJ, "null"),
}


def _spec(f: dataclasses.Field[Any]) -> Any:
    return _JSON_OF[str(f.type)]


def _required(cls: type[Event]) -> dict[str, Any]:
    return {(f.metadata["key"] or f.name): _spec(f) for f in event_fields(cls) if not f.metadata["optional"]}


#: Fields every event has.
BASE_FIELDS: dict[str, Any] = {"event": _STR, **_required(Event)}
#: name -> the fields it carries beyond BASE_FIELDS (a JSON type or a tuple of them).
EVENT_FIELDS: dict[str, dict[str, Any]] = {
    name: {k: v for k, v in _required(cls).items() if k not in BASE_FIELDS} for name, cls in EVENT_TYPES.items()
}
#: The event of a failed state, named by its trigger (``missed_junction`` …).
FAILURE_FIELDS: dict[str, Any] = {k: v for k, v in _required(FailureEvent).items() if k not in BASE_FIELDS}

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


class _Plan:
    """What checking and parsing a record of one type needs, computed once per type."""

    __slots__ = ("fields", "required", "keys")

    def __init__(self, cls: type[Event]) -> None:
        fields = event_fields(cls)
        self.fields = [(f.metadata["key"] or f.name, _spec(f), not f.metadata["optional"]) for f in fields]
        self.required = [key for key, _, req in self.fields if req]
        self.keys = {(f.metadata["key"] or f.name): f.name for f in fields}


_PLANS = {cls: _Plan(cls) for cls in (Event, FailureEvent, OtherEvent, *EVENT_TYPES.values())}


def check_event(record: Mapping[str, Any], *, failure_names: frozenset[str] = frozenset()) -> list[str]:
    """What is wrong with one event record (empty: it matches its type).

    ``failure_names``: trigger names that are failure events of the run's
    step kinds (checked with FAILURE_FIELDS). Unknown names with the base
    fields are accepted: plugin steps report their own events. Optional
    fields (``run_id``, ``segment``, ``code`` ...) are checked when present.
    """
    problems = []
    name = record.get("event")
    cls: type[Event] = Event
    if isinstance(name, str):
        cls = EVENT_TYPES.get(name) or (FailureEvent if name in failure_names else Event)
    else:
        problems.append(f"{name}: 'event' = {name!r} is not {_STR}")
    for key, spec, required in _PLANS[cls].fields:
        if key not in record:
            if required:
                problems.append(f"{name}: missing '{key}'")
        elif not _matches(record[key], spec) and (required or record[key] is not None):
            problems.append(f"{name}: '{key}' = {record[key]!r} is not {spec}")
    return problems


def parse_event(record: Mapping[str, Any], *, failure_names: frozenset[str] = frozenset()) -> Event:
    """The typed event of one record (ValueError naming what is wrong). ``to_dict()`` gives the record back.

    A name this module does not list is a :class:`FailureEvent` when it has
    the failure fields (or is in ``failure_names``), else an :class:`OtherEvent`.
    """
    name = record.get("event")
    if not isinstance(name, str):
        raise ValueError(f"no event name ({name!r})")
    cls = EVENT_TYPES.get(name)
    internal: dict[str, Any] = {}
    if cls is None:
        failure = name in failure_names or all(k in record for k in FAILURE_FIELDS)
        cls, internal = (FailureEvent, {"trigger": name}) if failure else (OtherEvent, {"other": name})
        failure_names = failure_names | {name} if failure else failure_names
    problems = check_event(record, failure_names=failure_names)
    if problems:
        raise ValueError("; ".join(problems))
    keys = _PLANS[cls].keys
    values = {keys[k]: v for k, v in record.items() if k in keys}
    extra = {k: v for k, v in record.items() if k not in keys and k != "event"}
    return cls(**values, **internal, extra=extra)


def events_json_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of one line of ``events.jsonl``, version :data:`EVENTS_FORMAT`."""

    def props(cls: type[Event]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for f in event_fields(cls):
            spec = _spec(f)
            prop: dict[str, Any] = {"type": list(spec) if isinstance(spec, tuple) else spec}
            if f.metadata["unit"]:
                prop["x-unit"] = f.metadata["unit"]
            if f.metadata["doc"]:
                prop["description"] = f.metadata["doc"]
            out[f.metadata["key"] or f.name] = prop
        return out

    base = {"event": {"type": _STR}, **props(Event)}
    variants = [
        {
            "if": {"properties": {"event": {"const": name}}},
            "then": {"properties": props(cls), "required": sorted({"event", *_required(cls)})},
        }
        for name, cls in EVENT_TYPES.items()
    ]
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": f"https://airo-mission.invalid/schema/events/{EVENTS_FORMAT}",
        "title": "airo_mission events.jsonl line",
        "description": "One event of a run (engine/events.py). Fields not listed are allowed (plugins, "
                       "later versions); a failure of a state is named by its trigger and has "
                       + ", ".join(FAILURE_FIELDS) + ".",
        "x-version": EVENTS_FORMAT,
        "type": "object",
        "properties": base,
        "required": sorted(BASE_FIELDS),
        "allOf": variants,
    }


def schema_text() -> str:
    """The checked-in ``schema/events.schema.json`` (regenerate: ``python -m airo_mission.engine.events``)."""
    return json.dumps(events_json_schema(), indent=2, ensure_ascii=False) + "\n"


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


if __name__ == "__main__":  # pragma: no cover - regenerates schema/events.schema.json
    sys.stdout.write(schema_text())
