"""Example plugin for airo-mission: the ``consecutive`` T-branch detector."""

from importlib.metadata import PackageNotFoundError, version

from airo_detector_example.consecutive import ConsecutiveDetector, ConsecutiveParams

try:
    __version__ = version("airo-detector-example")
except PackageNotFoundError:  # running from a source tree
    __version__ = "0.0.0"

__all__ = ["ConsecutiveDetector", "ConsecutiveParams", "__version__"]
