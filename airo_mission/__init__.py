"""airo_mission: missions for the AIRo-5.2 in-pipe inspection robot.

Write a mission as YAML, validate it, dry-run it on the built-in simulator,
then run it on the robot over CAN.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("airo-mission")
except PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0.0.0"

__all__ = ["__version__"]
