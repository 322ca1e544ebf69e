"""The registries a mission's names are checked against (backends, their options, steps, detectors).

Built from the installed entry points once per process (scanning them costs
~2 ms); tests and embedding applications build their own.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

from airo_mission.registry import (
    BACKEND_OPTIONS,
    BACKENDS,
    BUILTIN_BACKEND_OPTIONS,
    DETECTORS,
    STEPS,
    Registry,
    plugin_distributions,
)

__all__ = ["Registries", "options_registry", "default_registries", "installed_plugins"]


@dataclass
class Registries:
    """The plugin registries a mission's names are checked against.

    ``backend_options`` holds backends' ``Options`` models registered apart from
    the backends (entry-point group ``airo_mission.backend_options``), so that
    checking a mission's options imports no simulator and no CAN stack; a
    backend without such an entry (or registered in code) is asked for its
    ``Options`` attribute, as before.
    """

    backends: Registry
    steps: Registry
    detectors: Registry
    backend_options: Registry = field(default_factory=lambda: options_registry())

    @classmethod
    def from_entry_points(cls) -> Registries:
        return cls(
            Registry(BACKENDS, "backend"), Registry(STEPS, "step"), Registry(DETECTORS, "detector"),
            options_registry(),
        )


def options_registry() -> Registry:
    """Backends' ``Options`` models by backend name (entry points, this distribution's as a fallback)."""
    return Registry(BACKEND_OPTIONS, "backend options", defaults=BUILTIN_BACKEND_OPTIONS)


@lru_cache(maxsize=1)
def installed_plugins() -> dict[str, str]:
    """Installed plugin distributions, canonical name → name (package metadata, read once)."""
    return plugin_distributions()


@lru_cache(maxsize=1)
def default_registries() -> Registries:
    """Registries from the installed entry points (read once: scanning them costs ~2 ms)."""
    return Registries.from_entry_points()
