"""Which monitor a command-line run gets: the live view on a terminal, else status lines on stderr."""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from airo_mission.operator.control import control_for
from airo_mission.operator.run_map import EventLog, RunMap, session_mark
from airo_mission.operator.snapshot import Snapshot
from airo_mission.operator.status_lines import StatusLines

__all__ = ["monitor_for"]


@contextmanager
def monitor_for(session: Any, *, live: bool) -> Iterator[Any]:
    """Subscribe a snapshot to ``session`` and yield an object with ``idle(next_tick_s)``.

    The live view needs both stdin and stderr on a terminal (and ``live``);
    otherwise one status line per second goes to stderr, from the first
    second on (a dry-run that ends sooner prints none), and stdout stays the
    command's own output.
    """
    snapshot = Snapshot(session.loaded.mission.name, list(session.plan.kinds))
    session.subscribe(snapshot)
    if live and sys.stdin.isatty() and sys.stderr.isatty():
        run_map = RunMap(session.loaded, session_mark(session), view=snapshot.view)  # the snapshot's fold
        event_log = EventLog()
        session.subscribe(event_log)
        from airo_mission.operator.live_view import (
            LiveView,  # rich: only with a terminal to draw on
        )

        with LiveView(session, snapshot, run_map=run_map, event_log=event_log, control=control_for(session)) as view:
            yield view
    else:
        lines = StatusLines(session, snapshot)
        lines.last = time.monotonic()  # the first line after one second
        yield lines
