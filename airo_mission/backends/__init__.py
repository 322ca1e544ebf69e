"""Backends: the robots the engine can drive (sim, can, replay, plugins)."""

from airo_mission.backends.base import BRAKE, Backend, Command, FaultFlag, Mode, SensorFrame

__all__ = ["Backend", "Command", "FaultFlag", "Mode", "SensorFrame", "BRAKE"]
