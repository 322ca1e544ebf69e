"""Loading the mission file a command names, its errors printed the loader's way (one line each).

Apart from :mod:`.dry_run` so that ``graph`` loads a mission without importing
the engine session, the telemetry writers or the live outputs.
"""

from __future__ import annotations

import sys

from airo_mission.errors import MissionFileError
from airo_mission.mission.loader import LoadedMission, load_mission
from airo_mission.printable import printable

__all__ = ["load_or_report"]


def load_or_report(path: str) -> LoadedMission | None:
    """The loaded mission, or None after printing the loader's error lines on stderr (escaped, one each)."""
    try:
        return load_mission(path)
    except MissionFileError as exc:
        for item in exc.errors:
            print(printable(item.format()), file=sys.stderr)
        if not exc.errors:
            print(printable(str(exc)), file=sys.stderr)
        return None
