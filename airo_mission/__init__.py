"""airo_mission: missions for the AIRo-5.2 in-pipe inspection robot.

Write a mission as YAML, validate it, dry-run it on the built-in simulator,
then run it on the robot over CAN.
"""

from typing import Any

__all__ = ["__version__"]


def __getattr__(name: str) -> Any:
    """``__version__`` on first use: importlib.metadata is ~40 ms that ``--help`` and start-up need not pay.

    The CLI's error boundary starts in its ``main``; everything imported
    before it (this package, the CLI module) is kept small, so a Ctrl-C at
    start-up falls inside the boundary (issue 29 item 3).
    """
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            found = version("airo-mission")
        except PackageNotFoundError:  # running from a source tree that was not installed
            found = "0.0.0"
        globals()["__version__"] = found
        return found
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
