"""The ``can`` backend's options (``backend: {can: {...}}``): a light module, apart from python-can.

Registered under the entry-point group ``airo_mission.backend_options``, so
``validate`` checks a CAN mission without importing python-can or cantools;
:class:`~airo_mission.backends.can.backend.CanBackend` takes it as its ``Options``.
"""

from __future__ import annotations

from pydantic import Field

from airo_mission.mission.pipe import StrictModel

__all__ = ["CanOptions"]


class CanOptions(StrictModel):
    """Bus settings; absent ones come from python-can's own configuration."""

    interface: str | None = Field(None, min_length=1, max_length=64)
    channel: str | None = Field(None, min_length=1, max_length=256)
    bitrate: int | None = Field(None, gt=0, le=8_000_000)
    port: int | None = Field(
        None, ge=1, le=65535,
        description="UDP port of the udp_multicast interface (python-can's default 43113). Linux delivers a "
                    "multicast datagram to every socket bound to its port that any process joined a group "
                    "for, so two emulated robots on one machine need different ports, not only groups",
    )
