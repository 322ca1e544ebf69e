"""JSON Schema of mission and pipe files, for editors (yaml-language-server) and tools.

pydantic's ``model_json_schema()`` is the source; a few things it cannot
express are added here: the ``$schema`` dialect, "one key per step/backend"
(``minProperties``/``maxProperties``), a plugin step that must not use a
built-in kind's name (so ``oneOf`` picks exactly one alternative), and the
robot parameter names ``robot_overrides`` accepts, and every registered
backend's options and detector's (and, for ``airo-mission schema``, plugin
step's) parameter model. Keys are sorted so that the
checked-in copy (``schema/mission.schema.json``) diffs cleanly.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from typing import Any

from pydantic import BaseModel

from airo_mission.errors import UnknownNameError
from airo_mission.mission.backend_options import options_model, options_source
from airo_mission.mission.checks import Registries
from airo_mission.mission.model import BUILTIN_STEP_KINDS, Mission
from airo_mission.mission.pipe import PipeNetwork
from airo_mission.registry import PROJECT_DISTRIBUTION, PluginLoadError, Registry
from airo_mission.robot.params import RobotParams

__all__ = ["DIALECT", "mission_schema", "pipe_schema", "schema_text"]

DIALECT = "https://json-schema.org/draft/2020-12/schema"
_OPTIONS = {"type": ["object", "null"]}


def _add_model(defs: dict[str, Any], model: type[BaseModel], what: str) -> dict[str, Any]:
    """``model``'s schema into ``defs`` (under its class name, or ``what``-prefixed when that is taken).

    The reference to it, as a value that may also be null (``{sim: }``).
    """
    sub = model.model_json_schema(ref_template="#/$defs/{model}")
    nested = sub.pop("$defs", {})
    key = model.__name__
    if defs.get(key, sub) != sub:
        key = f"{what}_{key}"
    for name, value in nested.items():
        defs.setdefault(name, value)
    defs[key] = sub
    return {"anyOf": [{"$ref": f"#/$defs/{key}"}, {"type": "null"}]}


def _wanted(registry: Registry, name: str, plugins: bool) -> bool:
    """This distribution's names always; a plugin's when asked for (``airo-mission schema``)."""
    provider = registry.provider(name)
    if provider == PROJECT_DISTRIBUTION:
        return True
    return plugins and provider is not None


def _model_properties(defs: dict[str, Any], registry: Registry, plugins: bool,
                      model_of: Callable[[str], Any], what: str, skipped: list[str]) -> dict[str, Any]:
    """One property per name of ``registry`` with its parameter model's schema (a mapping without one).

    A plugin that fails to import (any way: SystemExit and KeyboardInterrupt too) is left out, and
    why is added to ``skipped``: the rest of the schema is still printed.
    """
    properties: dict[str, Any] = {}
    for name in registry.names():
        if not _wanted(registry, name, plugins):
            continue
        try:
            model = model_of(name)
        except PluginLoadError as exc:  # left to additionalProperties (validate reports it at its name)
            skipped.append(str(exc))
            continue
        except UnknownNameError:
            continue
        if isinstance(model, type) and issubclass(model, BaseModel):
            properties[name] = _add_model(defs, model, what)
        else:
            properties[name] = _OPTIONS
    return properties


def _backend_spec(defs: dict[str, Any], regs: Registries, plugins: bool, skipped: list[str]) -> dict[str, Any]:
    """``backend:`` from the registry: one property per backend this distribution provides.

    Each backend's ``Options`` model gives its property's schema (the same
    model the loader validates with, found the same way: mission/backend_options.py,
    ``options_source``), so an editor completes ``sim``'s noise fields.
    Plugin backends depend on what is installed, so the checked-in schema
    does not list them (``airo-mission schema`` does): any other name takes
    a mapping, and ``airo-mission validate`` checks it against the plugin's own model.
    """

    def model_of(name: str) -> Any:
        return options_model(options_source(name, regs.backends, regs.backend_options))

    return {
        "title": "BackendSpec",
        "description": "One backend by its registry name with its options; the options are checked by "
                       "that backend's own model (built-in or plugin).",
        "type": "object",
        "minProperties": 1,
        "maxProperties": 1,
        "properties": _model_properties(defs, regs.backends, plugins, model_of, "backend", skipped),
        "additionalProperties": _OPTIONS,
    }


def _params_of(registry: Registry) -> Callable[[str], Any]:
    return lambda name: getattr(registry.get(name), "Params", None)


def mission_schema(backends: Registry | None = None, *, registries: Registries | None = None,
                   plugins: bool = False, skipped: list[str] | None = None) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of mission files, version 1.

    Backends, detectors and plugin step kinds come from ``registries`` (the
    installed entry points by default; ``backends`` replaces its backends),
    each with its parameter model, so an editor flags
    ``detector: {moving_average: {threshold_deg: "one"}}`` as ``validate``
    does. ``plugins``: installed plugins' names and models too (what
    ``airo-mission schema`` prints); the checked-in copy has this
    distribution's only. ``skipped`` gets one line per plugin that failed to load.
    """
    skipped = [] if skipped is None else skipped
    regs = registries or Registries.from_entry_points()
    if backends is not None:
        regs = dataclasses.replace(regs, backends=backends)
    schema = Mission.model_json_schema()
    defs = schema.get("$defs", {})
    defs["PluginStep"] = {
        "description": "A step kind provided by a plugin: one key (its name) with its parameters.",
        "type": "object",
        "minProperties": 1,
        "maxProperties": 1,
        "propertyNames": {"not": {"enum": list(BUILTIN_STEP_KINDS)}},
        "additionalProperties": _OPTIONS,
        "title": "PluginStep",
    }
    if plugins:
        steps = _model_properties(defs, regs.steps, plugins, _params_of(regs.steps), "step", skipped)
        steps = {k: v for k, v in steps.items() if k not in BUILTIN_STEP_KINDS}
        if steps:
            defs["PluginStep"]["properties"] = steps
    defs["BackendSpec"] = _backend_spec(defs, regs, plugins, skipped)
    tbranch = defs.get("TBranchParams", {}).get("properties", {})
    if "detector" in tbranch:
        detector = tbranch["detector"]
        detector.update(minProperties=1, maxProperties=1)
        detector["properties"] = _model_properties(defs, regs.detectors, plugins, _params_of(regs.detectors),
                                                   "detector", skipped)
        detector["additionalProperties"] = _OPTIONS
    overrides = schema["properties"]["robot_overrides"]
    overrides["propertyNames"] = {"enum": sorted(set(RobotParams.model_fields) - {"name"})}
    return {"$schema": DIALECT, "$comment": "generated by `airo-mission schema --no-plugins`", **schema}


def pipe_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of pipe network files."""
    schema = PipeNetwork.model_json_schema()
    return {"$schema": DIALECT, "$comment": "generated by `airo-mission schema --pipe`", **schema}


def schema_text(pipe: bool = False, *, plugins: bool = False, skipped: list[str] | None = None) -> str:
    """The schema as stable JSON text (sorted keys, two-space indent, final newline); see :func:`mission_schema`."""
    schema = pipe_schema() if pipe else mission_schema(plugins=plugins, skipped=skipped)
    return json.dumps(schema, indent=2, sort_keys=True, ensure_ascii=False) + "\n"
