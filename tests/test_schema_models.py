"""The editor sees what validate sees: the JSON Schema carries the detectors' and backends' parameter models.

yaml-language-server flags what the schema says; these tests walk the
checked-in schema (and ``airo-mission schema``'s, with installed plugins) the
way a JSON Schema validator does for the keywords pydantic writes here
(``$ref``, ``anyOf``, ``type``, ``properties``, ``additionalProperties``,
``minimum``/``exclusiveMinimum``), on the examples the issue names.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from airo_mission.registry import DETECTORS, Registry

REPO = Path(__file__).resolve().parent.parent
SCHEMA = json.loads((REPO / "schema" / "mission.schema.json").read_text(encoding="utf-8"))
_TYPES = {"object": dict, "array": list, "string": str, "boolean": bool, "null": type(None)}


def _is(value: Any, name: str) -> bool:
    if name == "number":
        return isinstance(value, int | float) and not isinstance(value, bool)
    if name == "integer":
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, _TYPES[name])


def problems(schema: dict[str, Any], value: Any, root: dict[str, Any], where: str = "") -> list[str]:
    """What a validator reports for ``value`` (the subset of keywords this project's schema uses)."""
    if "$ref" in schema:
        return problems(root["$defs"][schema["$ref"].rsplit("/", 1)[-1]], value, root, where)
    if "anyOf" in schema:
        found = [problems(s, value, root, where) for s in schema["anyOf"]]
        return [] if any(not f for f in found) else min(found, key=len)
    types = schema.get("type")
    if types is not None and not any(_is(value, t) for t in ([types] if isinstance(types, str) else types)):
        return [f"{where or '/'}: {value!r} is not {types}"]
    out: list[str] = []
    if _is(value, "number") and "exclusiveMinimum" in schema and value <= schema["exclusiveMinimum"]:
        out.append(f"{where}: {value} <= {schema['exclusiveMinimum']}")
    if isinstance(value, dict):
        props = schema.get("properties", {})
        for key, item in value.items():
            if key in props:
                out += problems(props[key], item, root, f"{where}/{key}")
            elif schema.get("additionalProperties") is False:
                out.append(f"{where}/{key}: not allowed")
            elif isinstance(schema.get("additionalProperties"), dict):
                out += problems(schema["additionalProperties"], item, root, f"{where}/{key}")
    return out


def _detector(value: Any, schema: dict[str, Any] = SCHEMA) -> list[str]:
    return problems(schema["$defs"]["TBranchParams"]["properties"]["detector"], value, schema, "/detector")


def test_a_detector_parameter_of_the_wrong_type_is_flagged_as_validate_flags_it() -> None:
    assert _detector({"moving_average": {"threshold_deg": "one"}}) == [
        "/detector/moving_average/threshold_deg: 'one' is not number"]
    assert _detector({"moving_average": {"threshold_deg": 1.5, "min_samples": 10}}) == []
    assert _detector({"moving_average": {"treshold_deg": 1.5}}) == ["/detector/moving_average/treshold_deg: not allowed"]
    assert _detector({"cusum": {"threshold_sigma": -1}}) != []
    assert _detector({"sea_torque": None}) == []  # `sea_torque:` with no parameters


def test_every_built_in_detector_and_backend_has_its_model_in_the_schema() -> None:
    registry = Registry(DETECTORS, "detector")
    props = SCHEMA["$defs"]["TBranchParams"]["properties"]["detector"]["properties"]
    built_in = [n for n in registry.names() if registry.provider(n) == "airo-mission"]
    assert sorted(props) == sorted(built_in) and len(built_in) >= 3
    for name in built_in:
        model = registry.get(name).Params
        ref = props[name]["anyOf"][0]["$ref"].rsplit("/", 1)[-1]
        assert sorted(SCHEMA["$defs"][ref]["properties"]) == sorted(model.model_fields), name
    backends = SCHEMA["$defs"]["BackendSpec"]["properties"]
    assert sorted(backends) == ["can", "replay", "sim"]
    spec = SCHEMA["$defs"]["BackendSpec"]
    assert problems(spec, {"sim": {"seed": "four"}}, SCHEMA) == ["/sim/seed: 'four' is not integer"]
    assert problems(spec, {"can": {"bitrate": 500000}}, SCHEMA) == []


def test_the_schema_command_adds_installed_plugins_models() -> None:
    from importlib.metadata import PackageNotFoundError, distribution

    try:
        distribution("airo-detector-example")
    except PackageNotFoundError:
        pytest.skip("the example plugin is not installed")
    run = [sys.executable, "-m", "airo_mission.cli", "schema"]
    with_plugins = json.loads(subprocess.run(run, capture_output=True, text=True, timeout=120, check=True).stdout)
    without = json.loads(subprocess.run([*run, "--no-plugins"], capture_output=True, text=True, timeout=120,
                                        check=True).stdout)
    assert "consecutive" in with_plugins["$defs"]["TBranchParams"]["properties"]["detector"]["properties"]
    assert "consecutive" not in without["$defs"]["TBranchParams"]["properties"]["detector"]["properties"]
    assert without == SCHEMA  # the checked-in copy
    assert _detector({"consecutive": {"threshold_deg": "x"}}, with_plugins) != []


@pytest.mark.parametrize("source", ["import sys\nsys.exit(0)\n", "raise KeyboardInterrupt\n",
                                    "raise RuntimeError('no licence server')\n"],
                         ids=["sys.exit", "KeyboardInterrupt", "RuntimeError"])
def test_a_plugin_that_fails_to_import_is_left_out_of_the_schema_with_a_warning(tmp_path: Path,
                                                                              source: str) -> None:
    import os

    (tmp_path / "airo_bad.py").write_text(source, encoding="utf-8")
    info = tmp_path / "airo_bad-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: airo-bad\nVersion: 0.1\n", encoding="utf-8")
    (info / "entry_points.txt").write_text("[airo_mission.detectors]\nbad = airo_bad:Detector\n", encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(REPO), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-m", "airo_mission.cli", "schema"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    schema = json.loads(proc.stdout)  # stdout is the schema alone
    detectors = schema["$defs"]["TBranchParams"]["properties"]["detector"]["properties"]
    assert "bad" not in detectors and "moving_average" in detectors
    assert "Traceback" not in proc.stderr
    assert proc.stderr.startswith("airo-mission: warning: detector 'bad' (airo_bad:Detector) failed to load: ")
    assert proc.stderr.rstrip().endswith("; left out of the schema")
