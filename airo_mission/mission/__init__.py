"""Mission and pipe files: models, safe loading, precise errors, JSON Schema."""

from airo_mission.mission.loader import LoadedMission, builtin_courses, load_mission, load_pipe
from airo_mission.mission.model import Mission
from airo_mission.mission.pipe import PipeNetwork

__all__ = ["Mission", "PipeNetwork", "LoadedMission", "load_mission", "load_pipe", "builtin_courses"]
