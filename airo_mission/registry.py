"""Name → class registries over entry-point groups, scoped to an instance.

Built-ins are registered through the project's own entry points (lazy
``module:Class`` strings), so a built-in and a plugin are found the same way.
Nothing is imported until asked for; a plugin that fails to import disables
only itself and is reported with its error. Registries are plain instances,
not process globals, so tests build their own.
"""

from __future__ import annotations

import importlib
import os
import re
import sys
from collections.abc import Iterable, Mapping
from importlib.metadata import distributions
from typing import Any

from airo_mission.errors import UnknownNameError
from airo_mission.names import suggest

__all__ = [
    "Registry",
    "BACKENDS",
    "STEPS",
    "DETECTORS",
    "CAPTURES",
    "BACKEND_OPTIONS",
    "BUILTIN_BACKEND_OPTIONS",
    "PluginLoadError",
    "PROJECT_DISTRIBUTION",
    "canonical_distribution",
    "plugin_distributions",
]

BACKENDS = "airo_mission.backends"
STEPS = "airo_mission.steps"
DETECTORS = "airo_mission.detectors"
CAPTURES = "airo_mission.captures"
#: A backend's ``Options`` model under the backend's own name, importable apart from the backend
#: (``validate`` checks options without importing a simulator or a CAN stack).
BACKEND_OPTIONS = "airo_mission.backend_options"
#: This distribution's entries of :data:`BACKEND_OPTIONS` (as in pyproject.toml), for an install
#: whose metadata predates the group (an editable install made before it): used only for names
#: the installed entry points do not list.
BUILTIN_BACKEND_OPTIONS = {
    "sim": "airo_mission.backends.sim.options:SimOptions",
    "can": "airo_mission.backends.can.options:CanOptions",
    "replay": "airo_mission.backends.replay.options:ReplayOptions",
}
#: The distribution of this framework: names it provides need no ``plugins:`` entry.
PROJECT_DISTRIBUTION = "airo-mission"
_GROUP_PREFIX = "airo_mission."


def canonical_distribution(name: str) -> str:
    """A distribution name compared the way pip compares them (PEP 503: case, ``-_.`` alike)."""
    return re.sub(r"[-_.]+", "-", name).lower()


def plugin_distributions() -> dict[str, str]:
    """Installed distributions other than this one with entry points in an ``airo_mission.*`` group.

    Maps the canonical name to the name as the distribution spells it. Read from
    package metadata only: nothing is imported.
    """
    return dict(_scan().plugins)


class _Scan:
    """Every ``airo_mission.*`` entry point of the installed distributions, read in one pass."""

    def __init__(self) -> None:
        #: group -> [(name, value, providing distribution), ...] in the order Python finds them
        self.groups: dict[str, list[tuple[str, str, str | None]]] = {}
        #: canonical name -> name, of the distributions other than this one that provide any
        self.plugins: dict[str, str] = {}
        seen: set[str] = set()
        for dist in distributions():
            # Most installed distributions have nothing for us: their entry_points.txt (if any) is
            # read as text and skipped without parsing it or their metadata (~1 ms a hundred).
            text = dist.read_text("entry_points.txt")
            if not text or f"[{_GROUP_PREFIX}" not in text:
                continue
            name = dist.metadata["Name"] or dist.name
            key = canonical_distribution(name)
            if key in seen:  # the same distribution twice on sys.path: the first one found wins
                continue
            seen.add(key)
            mine = [ep for ep in dist.entry_points if ep.group.startswith(_GROUP_PREFIX)]
            for ep in mine:
                self.groups.setdefault(ep.group, []).append((ep.name, ep.value, name))
            if mine and key != PROJECT_DISTRIBUTION:
                self.plugins.setdefault(key, name)


#: (signature of the installed distributions, what they provide)
_SCANNED: list[tuple[tuple[tuple[str, int], ...], _Scan]] = []


def _installed_signature() -> tuple[tuple[str, int], ...]:
    """What the installed distributions depend on: each ``sys.path`` entry and its modification time.

    Installing or removing a distribution adds or removes a ``*.dist-info``
    folder, which changes its folder's time, and a changed ``sys.path``
    changes the list; either makes the next registry scan again. This is
    what ``importlib.metadata`` itself keys its folder listings on.
    """
    sig = []
    for entry in sys.path:
        try:
            sig.append((entry, os.stat(entry or ".").st_mtime_ns))
        except OSError:
            sig.append((entry, -1))
    return tuple(sig)


def _scan() -> _Scan:
    """The installed distributions' entry points, kept until they change (:func:`_installed_signature`).

    One pass over the installed metadata for every group and the plugin list
    (a pass per group read every distribution's files each time: ~15 ms a
    group with a hundred distributions, more than validating a mission).
    Registries stay separate instances; only this read of the metadata is shared.
    """
    sig = _installed_signature()
    if _SCANNED and _SCANNED[0][0] == sig:
        return _SCANNED[0][1]
    scan = _Scan()
    _SCANNED[:] = [(sig, scan)]
    return scan


def _group_entry_points(group: str) -> list[tuple[str, str, str | None]]:
    """The group's entry points as (name, value, distribution name), from the installed metadata."""
    return list(_scan().groups.get(group, ()))


class PluginLoadError(UnknownNameError):
    """A registered name whose module failed to import (the plugin is disabled)."""


class Registry:
    """Names of one kind (backends, steps, detectors) mapped to lazily imported objects."""

    def __init__(
        self,
        group: str,
        kind: str,
        extra: Mapping[str, str | Any] | None = None,
        *,
        use_entry_points: bool = True,
        defaults: Mapping[str, str] | None = None,
    ) -> None:
        self.group = group
        self.kind = kind
        self._targets: dict[str, str | Any] = {}
        self._providers: dict[str, str] = {}
        if use_entry_points:
            for name, value, provider in _group_entry_points(group):
                if name in self._targets:
                    continue
                self._targets[name] = value
                if provider is not None:
                    self._providers[name] = provider
        for name, value in (defaults or {}).items():
            if name not in self._targets:
                self._targets[name] = value
                self._providers[name] = PROJECT_DISTRIBUTION
        self._targets.update(extra or {})
        for name in extra or {}:
            self._providers.pop(name, None)
        self._loaded: dict[str, Any] = {}
        self._broken: dict[str, str] = {}

    def names(self) -> list[str]:
        return sorted(self._targets)

    def __contains__(self, name: object) -> bool:
        return name in self._targets

    def register(self, name: str, target: str | Any) -> None:
        """Add ``name`` (a ``module:attr`` string or the object itself)."""
        self._targets[name] = target
        self._providers.pop(name, None)
        self._loaded.pop(name, None)
        self._broken.pop(name, None)

    def registered_in_code(self, name: str) -> bool:
        """``name`` was registered as an object (tests, embedding applications), not as an import path."""
        return name in self._targets and not isinstance(self._targets[name], str)

    def provider(self, name: str) -> str | None:
        """The distribution whose entry point registered ``name`` (None: registered in code)."""
        return self._providers.get(name)

    def get(self, name: str) -> Any:
        """The object called ``name``; UnknownNameError with a suggestion if there is none."""
        if name in self._loaded:
            return self._loaded[name]
        if name not in self._targets:
            known = self.names()
            raise UnknownNameError(
                f"unknown {self.kind} '{name}'{suggest(name, known)}; known: {', '.join(known)}"
            )
        if name in self._broken:
            raise PluginLoadError(self._broken[name])
        target = self._targets[name]
        if isinstance(target, str):
            try:
                obj = _import(target)
            except BaseException as exc:  # noqa: BLE001 - a broken plugin must only disable itself
                # SystemExit (a plugin calling sys.exit on import) and KeyboardInterrupt too:
                # either would otherwise end the command with no output, or a traceback.
                message = f"{self.kind} '{name}' ({target}) failed to load: {_describe(exc)}"
                self._broken[name] = message
                raise PluginLoadError(message) from exc
        else:
            obj = target
        self._loaded[name] = obj
        return obj

    def available(self) -> Iterable[str]:
        """Names that load; broken ones are skipped (and remembered with their error)."""
        for name in self.names():
            try:
                self.get(name)
            except PluginLoadError:
                continue
            yield name


def _describe(exc: BaseException) -> str:
    """``Type: message`` of a plugin's import error (``SystemExit: 0`` says what the plugin did)."""
    text = str(exc)
    if isinstance(exc, SystemExit):
        text = f"exit({exc.code!r}) on import"
    elif isinstance(exc, KeyboardInterrupt):
        text = "interrupted while importing"
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _import(target: str) -> Any:
    module_name, _, attr = target.partition(":")
    obj: Any = importlib.import_module(module_name)
    for part in attr.split(".") if attr else []:
        obj = getattr(obj, part)
    return obj
