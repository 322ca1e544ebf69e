"""Typed events (engine/events.py, engine/event_types.py): every record of a real run parses into its type.

The checked-in ``schema/events.schema.json`` is the generated one; a record
round-trips through its type unchanged; ``run_id``/``segment`` (format 2),
end events with a ``reason`` and an inspect step's ``code``/``note`` are
accepted; a field whose name carries a unit has that unit in its metadata.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from airo_mission.engine.event_types import StepEntered
from airo_mission.engine.events import (
    EVENT_FIELDS,
    EVENT_TYPES,
    EVENTS_FORMAT,
    Event,
    FailureEvent,
    OtherEvent,
    check_event,
    events_json_schema,
    parse_event,
    schema_text,
)
from airo_mission.engine.session import execute
from airo_mission.mission.loader import load_mission

ROOT = Path(__file__).resolve().parent.parent
FAILURES = frozenset({"missed_junction", "approach_stalled", "traverse_stalled", "tracking_error", "joint_overload",
                      "attempt_timeout", "settle_stalled", "stalled", "backoff_stalled", "roll_timeout"})


def test_the_checked_in_schema_is_the_generated_one() -> None:
    path = ROOT / "schema" / "events.schema.json"
    assert path.read_text(encoding="utf-8") == schema_text(), (
        "regenerate: python -m airo_mission.engine.events > schema/events.schema.json")
    doc = json.loads(path.read_text(encoding="utf-8"))
    assert doc["x-version"] == EVENTS_FORMAT and doc["$id"].endswith(f"/{EVENTS_FORMAT}")
    assert [v["if"]["properties"]["event"]["const"] for v in doc["allOf"]] == list(EVENT_TYPES)


@pytest.mark.parametrize("mission", ["course-D.yaml", "inspection-route.yaml", "gas-main.yaml"])
def test_every_record_of_a_dry_run_parses_into_its_type(tmp_path: Path, mission: str) -> None:
    out = tmp_path / "run"
    execute(load_mission(ROOT / "missions" / mission), backend_name="sim", seed=2, out_dir=out)
    records = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert records
    for record in records:
        typed = parse_event(record, failure_names=FAILURES)
        assert typed.to_dict() == record
        assert type(typed) is EVENT_TYPES.get(record["event"], FailureEvent if record["event"] in FAILURES
                                              else OtherEvent), record
        # what h3 adds to every record, and a reason on an end event: accepted, kept
        later = {**record, "run_id": "20261224T000000Z-abc", "segment": 1}
        assert parse_event(later, failure_names=FAILURES).to_dict() == later
    assert any(isinstance(parse_event(r), StepEntered) for r in records)


def test_a_record_missing_a_field_or_with_a_wrong_type_does_not_parse() -> None:
    good = {"event": "step_entered", "t_s": 1.0, "distance_m": 0.2, "step": 1, "kind": "straight", "attempt": 1,
            "started_s": 1.0}
    assert parse_event(good).step == 1  # type: ignore[attr-defined]
    for bad, why in (({**good, "step": "1"}, "'step'"), ({k: v for k, v in good.items() if k != "kind"}, "kind"),
                     ({**good, "segment": "0"}, "segment"), ({**good, "t_s": float("nan")}, "t_s"),
                     ({**good, "event": 3}, "event")):
        with pytest.raises(ValueError, match=why):
            parse_event(bad)
    assert check_event({**good, "run_id": None}) == []  # an optional field may be null


def test_events_are_frozen_and_units_are_declared() -> None:
    e = parse_event({"event": "retry", "t_s": 1.0, "distance_m": 0.5, "step": 1, "failed_attempt": 1,
                     "next_attempt": 2, "backoff_m": 0.25, "reason": "missed"})
    with pytest.raises(dataclasses.FrozenInstanceError):
        e.t_s = 2.0  # type: ignore[misc]
    for cls in (Event, *EVENT_TYPES.values()):
        for f in dataclasses.fields(cls):
            for suffix, unit in (("_m", "m"), ("_s", "s"), ("_deg", "deg")):
                if f.name.endswith(suffix) and f.name != "run_id":
                    assert f.metadata["unit"] == unit, (cls.__name__, f.name)
    schema = events_json_schema()
    retry = next(v for v in schema["allOf"] if v["if"]["properties"]["event"]["const"] == "retry")
    assert retry["then"]["properties"]["backoff_m"]["x-unit"] == "m"
    assert "run_id" not in retry["then"]["required"] and "backoff_m" in retry["then"]["required"]
    assert set(EVENT_FIELDS["inspection_started"]) == {"label", "dwell_s"}  # code and note are optional


def test_a_plugins_event_and_a_failure_keep_their_names_and_fields() -> None:
    plugin = {"event": "sonar_ping", "t_s": 3.0, "distance_m": 1.0, "range_m": 0.4}
    typed = parse_event(plugin)
    assert isinstance(typed, OtherEvent) and typed.event == "sonar_ping" and typed.to_dict() == plugin
    failure = {"event": "missed_junction", "t_s": 3.0, "distance_m": 1.0, "state": "step1_approach",
               "reason": "no trigger", "step": 1, "attempt": 2}
    typed = parse_event(failure)
    assert isinstance(typed, FailureEvent) and typed.event == "missed_junction" and typed.to_dict() == failure
