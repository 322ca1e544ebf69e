"""Mission and pipe files: models, safe loading, precise errors, JSON Schema.

The names below load on first use (PEP 562): importing a light submodule such
as :mod:`.pipe` (which the backends' ``Options`` modules do) must not load the
whole loader, or ``import airo_mission.backends.sim.options`` as a process's
first import would meet its own module half-initialised through the loader's
re-export of the built-in backends' options.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__all__ = ["Mission", "PipeNetwork", "LoadedMission", "load_mission", "load_pipe", "builtin_courses"]

_WHERE = {
    "LoadedMission": "loader", "builtin_courses": "loader", "load_mission": "loader", "load_pipe": "loader",
    "Mission": "model", "PipeNetwork": "pipe",
}

if TYPE_CHECKING:
    from airo_mission.mission.loader import LoadedMission, builtin_courses, load_mission, load_pipe
    from airo_mission.mission.model import Mission
    from airo_mission.mission.pipe import PipeNetwork


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{module}"), name)
