"""Fuzz target: the files of a run directory through the bounded readers (:mod:`airo_mission.bounded_io`).

Any bytes in: the first byte picks the file (``summary.json``,
``checkpoint.json``, ``events.jsonl``, ``telemetry.csv``), the rest is its
content, written into an otherwise empty run directory; only
:class:`~airo_mission.bounded_io.RunFileError` may come out of
``check_run_files``. The engine's own readers (checkpoint, rebuild) are for
their owners to add here. ``python fuzz/fuzz_run_dir.py tests/data/fuzz/run_dir/``.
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
    from airo_mission.bounded_io import Limits, RunFileError, check_run_files

_DIR = Path(tempfile.mkdtemp(prefix="airo-fuzz-run-dir-"))
atexit.register(shutil.rmtree, _DIR, True)
_NAMES = ("summary.json", "checkpoint.json", "events.jsonl", "telemetry.csv")
_LIMITS = Limits(max_bytes=1 << 20)


def test_one_input(data: bytes) -> None:
    if not data:
        return
    for old in _DIR.iterdir():
        old.unlink()
    name = _NAMES[data[0] % len(_NAMES)]
    (_DIR / name).write_bytes(data[1:])
    try:
        assert check_run_files(_DIR, _LIMITS) == [name]
    except RunFileError:
        pass


if __name__ == "__main__":
    _harness.main("run_dir", test_one_input)
