"""The live view's stand-in without a terminal (or with ``--quiet``/``--json``): a status line a second.

Apart from :mod:`.live_view` so that a dry-run without a terminal never imports
``rich`` (~10 ms of its start-up).
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

from airo_mission.operator.snapshot import Snapshot, status_line

__all__ = ["StatusLines"]


class StatusLines:
    """Without a terminal (or with ``--quiet``/``--json``): one status line per second on stderr."""

    def __init__(self, session: Any, snapshot: Snapshot, out: TextIO | None = None, every_s: float = 1.0) -> None:
        self.session, self.snapshot = session, snapshot
        self.out = out or sys.stderr
        self.every_s = every_s
        self.last = 0.0

    def idle(self, next_tick_s: float) -> None:
        now = time.monotonic()
        if now - self.last < self.every_s:
            return
        self.last = now
        runner = self.session.runner
        print(status_line(self.snapshot, runner.state, runner.clock.overruns), file=self.out, flush=True)
