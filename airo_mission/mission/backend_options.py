"""Backend options of a mission file: the spec (a registry name and options) and the built-ins' ``Options``.

Split from :mod:`.model` (the mission itself); re-exported there.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError, model_validator

# The built-in backends' options live beside their backends in light modules (no physics, no CAN
# stack), registered under the ``airo_mission.backend_options`` entry-point group; re-exported here.
from airo_mission.backends.can.options import CanOptions
from airo_mission.backends.replay.options import ReplayOptions
from airo_mission.backends.sim.options import FaultInjection, NoiseOptions, SimOptions
from airo_mission.errors import ConfigError
from airo_mission.registry import Registry

__all__ = [
    "NoiseOptions", "FaultInjection", "SimOptions", "CanOptions", "ReplayOptions", "BackendSpec",
    "options_model", "options_source", "validated_options", "options_for", "mission_paths",
]


class BackendSpec(BaseModel):
    """One backend by its registry name, with that backend's options: ``{NAME: {OPTIONS}}``.

    Built-in and plugin backends alike: the name is looked up in the backend
    registry and the options are validated by the backend class's own
    ``Options`` model (mission/checks.py, with file positions, when a mission is
    loaded; :func:`validated_options` for a mission built in code). Until then
    ``options`` is the mapping as written; after, it is the ``Options`` instance.
    Nothing here knows a backend by name, so a plugin is no second-class citizen.
    """

    model_config = ConfigDict(extra="allow", frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _one_key(cls, data: Any) -> Any:
        if not isinstance(data, dict) or len(data) != 1:
            raise ValueError("backend names exactly one backend: sim, can, replay or a plugin")
        (name, options), = data.items()
        if not isinstance(name, str):
            raise ValueError("a backend name is a string")
        if options is None:
            return {name: {}}
        if not isinstance(options, dict | BaseModel):
            raise ValueError(f"options of backend '{name}' must be a mapping")
        return data

    @property
    def name(self) -> str:
        return next(iter(self.model_extra or {"sim": None}))

    @property
    def options(self) -> Any:
        """The ``Options`` instance once validated, else the mapping as written."""
        return (self.model_extra or {})[self.name]

    def with_options(self, options: Any) -> BackendSpec:
        """The same backend with ``options`` (its validated ``Options`` instance)."""
        return BackendSpec.model_validate({self.name: options})


def options_model(backend_class: Any) -> type[BaseModel] | None:
    """The backend class's ``Options`` model (None: it takes any mapping)."""
    model = getattr(backend_class, "Options", None)
    return model if isinstance(model, type) and issubclass(model, BaseModel) else None


class _OptionsOnly:
    """Stands for a backend class whose ``Options`` model was registered apart from it."""

    def __init__(self, model: Any) -> None:
        self.Options = model


def options_source(name: str, backends: Registry, models: Registry) -> Any:
    """An object whose ``Options`` validates backend ``name``'s options, importing as little as it can.

    ``models`` is the ``airo_mission.backend_options`` registry: its model when
    the distribution that registered backend ``name`` registered it there too
    (``validate`` then imports no simulator and no CAN stack); else the
    backend class itself (a plugin with only a backend entry point, or a class
    registered in code, whose own ``Options`` decides). Raises the
    registries' UnknownNameError / PluginLoadError.
    """
    if name in models and models.provider(name) == backends.provider(name) \
            and not backends.registered_in_code(name):
        return _OptionsOnly(models.get(name))
    return backends.get(name)


def validated_options(backend_class: Any, options: Any) -> Any:
    """``options`` validated by the backend class's ``Options`` model (raises pydantic's ValidationError).

    An instance of the model is returned as it is; a backend without a model
    gets the mapping (``{}`` for none).
    """
    model = options_model(backend_class)
    if model is None:
        return {} if options is None else options
    if isinstance(options, model):
        return options
    if isinstance(options, BaseModel):
        options = options.model_dump()
    return model.model_validate({} if options is None else options)


def options_for(spec: BackendSpec, name: str, registry: Registry) -> Any:
    """Backend ``name``'s validated options for a mission whose backend is ``spec``.

    The mission's own when it names this backend, else the model's defaults
    (``dry-run`` of a CAN mission runs ``sim``). A backend whose options have
    no defaults (``replay`` needs its log) is a one-line ConfigError that says
    what to write.
    """
    raw = spec.options if spec.name == name else None
    try:
        return validated_options(registry.get(name), raw)
    except ValidationError as exc:
        first = exc.errors(include_url=False)[0]
        where = ".".join(str(p) for p in ("backend", name, *first["loc"]))
        raise ConfigError(f"{where}: {first['msg']} (the mission's backend is '{spec.name}'; "
                          f"write backend: {{{name}: {{...}}}} to run it on '{name}')") from None


def mission_paths(options: Any) -> list[tuple[str, str, str]]:
    """(field, value, what) of every option that names a file the mission's folder must hold.

    An ``Options`` model marks such a field with
    ``json_schema_extra={"x-mission-file": WHAT}`` (the replay backend's
    ``log_path``: "replay frame log"); the loader resolves it inside the
    mission's folder, as it does ``pipe:``, whatever the backend.
    """
    if not isinstance(options, BaseModel):
        return []
    found: list[tuple[str, str, str]] = []
    for name, info in type(options).model_fields.items():
        extra = info.json_schema_extra
        what = extra.get("x-mission-file") if isinstance(extra, dict) else None
        value = getattr(options, name)
        if isinstance(what, str) and isinstance(value, str):
            found.append((name, value, what))
    return found
