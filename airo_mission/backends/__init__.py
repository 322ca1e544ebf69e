"""Backends: the robots the engine can drive (sim, can, replay, plugins)."""

from airo_mission.backends.base import (
    BRAKE,
    Backend,
    BackendContext,
    Command,
    FaultFlag,
    Mode,
    SensorFrame,
)

__all__ = ["Backend", "BackendContext", "Command", "FaultFlag", "Mode", "SensorFrame", "BRAKE"]
