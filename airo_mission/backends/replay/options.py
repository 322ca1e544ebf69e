"""The ``replay`` backend's options (``backend: {replay: {log_path: ...}}``), apart from the backend.

Registered under the entry-point group ``airo_mission.backend_options``;
:class:`~airo_mission.backends.replay.backend.ReplayBackend` takes it as its ``Options``.
"""

from __future__ import annotations

from pydantic import Field

from airo_mission.mission.pipe import StrictModel

__all__ = ["ReplayOptions"]


class ReplayOptions(StrictModel):
    log_path: str = Field(
        min_length=1, max_length=4096, description="the CAN frame log to replay, inside the mission's folder",
        json_schema_extra={"x-mission-file": "replay frame log"},
    )
