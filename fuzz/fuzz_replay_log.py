"""Fuzz target: a CAN frame log (BLF bytes) replayed by the ``replay`` backend.

Any bytes in, written as ``frames.blf``; opening and reading it to the end
may raise only the project's own :class:`~airo_mission.errors.AiroMissionError`
(a damaged log is a ``BackendError``, a stale tick a ``SensorFault``).
Seed it with real logs: ``python fuzz/fuzz_replay_log.py DIR_WITH_BLF_FILES``.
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
    from airo_mission.backends.base import BRAKE
    from airo_mission.backends.replay.backend import ReplayBackend
    from airo_mission.errors import AiroMissionError

_DIR = Path(tempfile.mkdtemp(prefix="airo-fuzz-replay-"))
atexit.register(shutil.rmtree, _DIR, True)
_LOG = _DIR / "frames.blf"
_MAX_TICKS = 10_000


def test_one_input(data: bytes) -> None:
    _LOG.write_bytes(data)
    backend = ReplayBackend(_LOG)
    try:
        backend.open()
        for _ in range(_MAX_TICKS):
            try:
                backend.read()
            except AiroMissionError:
                if backend._index >= len(backend.ticks):  # the end of the log
                    break
            backend.send(BRAKE)
    except AiroMissionError:
        pass
    finally:
        backend.close()


if __name__ == "__main__":
    _harness.main("replay_log", test_one_input)
