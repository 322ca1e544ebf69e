"""Fuzz target: the mission loader (safe YAML, schema, robot/plugin checks, feasibility).

Any bytes in; the only exception allowed out is the project's own
:class:`~airo_mission.errors.AiroMissionError` (``MissionFileError`` with
positions). Anything else is a crash. Relative ``pipe:`` paths resolve in an
empty temporary directory, so the fuzzer cannot wander the file system.
``python fuzz/fuzz_mission.py -max_total_time=60 missions/`` seeds it with the
example missions.
"""

from __future__ import annotations

import atexit
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _harness  # noqa: E402

with _harness.instrumented(__name__):
    from airo_mission.errors import AiroMissionError
    from airo_mission.mission.loader import load_mission_text
    from airo_mission.mission.safe_yaml import decode_text

_BASE = Path(tempfile.mkdtemp(prefix="airo-fuzz-"))
atexit.register(shutil.rmtree, _BASE, True)


def test_one_input(data: bytes) -> None:
    try:
        text = decode_text(data, "<fuzz>")
        load_mission_text(text, "<fuzz>", _BASE)
    except AiroMissionError:
        pass


if __name__ == "__main__":
    _harness.main("mission", test_one_input)
