"""The JSON Schema export: in sync with the checked-in copy, and saying what the loader says."""

from __future__ import annotations

import json
from pathlib import Path

from airo_mission.mission.model import BUILTIN_STEP_KINDS
from airo_mission.mission.schema import DIALECT, mission_schema, pipe_schema, schema_text

REPO = Path(__file__).resolve().parent.parent


def test_checked_in_copies_are_in_sync() -> None:
    # Regenerate with: airo-mission schema --no-plugins -o schema/mission.schema.json
    #                  airo-mission schema --pipe -o schema/pipe.schema.json
    assert (REPO / "schema" / "mission.schema.json").read_text(encoding="utf-8") == schema_text()
    assert (REPO / "schema" / "pipe.schema.json").read_text(encoding="utf-8") == schema_text(
        pipe=True
    )


def test_dialect_and_stable_text() -> None:
    assert mission_schema()["$schema"] == DIALECT == pipe_schema()["$schema"]
    assert schema_text() == schema_text()
    assert json.loads(schema_text())["title"] == "Mission"


def test_one_key_per_step_and_backend() -> None:
    s = mission_schema()
    plugin = s["$defs"]["PluginStep"]
    assert plugin["maxProperties"] == 1
    assert set(plugin["propertyNames"]["not"]["enum"]) == set(BUILTIN_STEP_KINDS)
    assert s["$defs"]["BackendSpec"]["maxProperties"] == 1
    assert "max_speed_mps" in s["properties"]["robot_overrides"]["propertyNames"]["enum"]


def test_examples_use_only_schema_keys() -> None:
    import yaml

    props = set(mission_schema()["properties"])
    for path in (REPO / "missions").glob("*.yaml"):
        text = path.read_text(encoding="utf-8")
        assert text.startswith("# yaml-language-server: $schema=../schema/mission.schema.json")
        assert set(yaml.safe_load(text)) <= props
    for path in (REPO / "missions" / "pipes").glob("*.yaml"):
        text = path.read_text(encoding="utf-8")
        assert text.startswith("# yaml-language-server: $schema=../../schema/pipe.schema.json")
