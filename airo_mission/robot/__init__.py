"""Robot parameter sets and the SEA sensing chain shared by every backend."""

from airo_mission.robot.params import PROFILES, RobotParams, apply_overrides, robot_profile

__all__ = ["RobotParams", "PROFILES", "robot_profile", "apply_overrides"]
