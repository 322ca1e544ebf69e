"""Fuzz target: the pipe-network loader (``load_pipe`` on a file, and ``validate``'s ``check_file``).

Any bytes in, written to a temporary file; only the project's own
:class:`~airo_mission.errors.AiroMissionError` may come out of ``load_pipe``,
and ``check_file`` must never raise at all (it returns error items).
``python fuzz/fuzz_pipe.py -max_total_time=60 missions/pipes/`` seeds it.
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
    from airo_mission.mission.loader import check_file, load_pipe

_DIR = Path(tempfile.mkdtemp(prefix="airo-fuzz-pipe-"))
atexit.register(shutil.rmtree, _DIR, True)
_FILE = _DIR / "pipe.yaml"


def test_one_input(data: bytes) -> None:
    _FILE.write_bytes(data)
    try:
        load_pipe(str(_FILE))
    except AiroMissionError:
        pass
    items = check_file(_FILE)
    assert isinstance(items, list)


if __name__ == "__main__":
    _harness.main("pipe", test_one_input)
