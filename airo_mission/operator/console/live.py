"""The console's view of a live session: an observer in the tick thread, subscribers in the server's loop.

``row``/``event`` run in the tick thread and stay cheap: a row is folded
always (one reference), but published to the page at most every
:data:`ROW_PERIOD_S` of run time (10 Hz is what a person can follow); each
message is encoded once and handed to every subscriber's asyncio queue with
``loop.call_soon_threadsafe`` (the last row before each transition is
published too, so a detection's peak is on the page; never blocking the tick; a client that falls
:data:`QUEUE_MAX` messages behind loses the oldest ones, not the run).
The run's availability of every command is computed in the tick thread when
a row is published, so the page never reads the runner mid-tick.
"""

from __future__ import annotations

import asyncio
import json
import threading
import time
from collections import deque
from concurrent.futures import Future
from typing import Any

from airo_mission.operator.console.fold import COMMAND_NAMES, ConsoleFold
from airo_mission.operator.console.graph import graph_doc
from airo_mission.operator.control import ControlLock, control_for
from airo_mission.operator.run_map import RunMap, session_mark
from airo_mission.telemetry.channels import row_message
from airo_mission.telemetry.rows import TelemetryRow

__all__ = ["LiveSource", "ROW_PERIOD_S", "QUEUE_MAX", "END"]

ROW_PERIOD_S = 0.1
QUEUE_MAX = 2000
#: rows and events the page gets when it (re)loads: the last minute at 10 Hz, the events of the run
HISTORY_ROWS = 600
HISTORY_EVENTS = 5000
#: the message that ends a subscriber's stream
END = None

_NOT_STARTED = "the run is not going (not started yet, or ended)"


class LiveSource:
    """The console's source over a running :class:`~airo_mission.engine.session.Session`."""

    read_only = False
    live = True

    def __init__(self, session: Any) -> None:
        self.session = session
        self.fold = ConsoleFold(session.loaded.mission.name, list(session.plan.kinds))
        #: the pipe map (chainage, next feature, end of step, inspect stop) and the backend mark
        self.run_map = RunMap(session.loaded, session_mark(session), view=self.fold.view)  # one fold, shared
        #: one commander at a time, shared with the terminal (operator/control.py)
        self.control: ControlLock = control_for(session)
        self._graph = graph_doc(session.plan.spec, list(session.plan.kinds), session.loaded.mission.name)
        self._availability: dict[str, str | None] = dict.fromkeys(COMMAND_NAMES, _NOT_STARTED)
        self._state_doc = self._doc()
        self._rows: deque[str] = deque(maxlen=HISTORY_ROWS)
        self._events: deque[str] = deque(maxlen=HISTORY_EVENTS)
        self._subscribers: tuple[tuple[asyncio.AbstractEventLoop, asyncio.Queue[str | None]], ...] = ()
        self._lock = threading.Lock()
        self._next_row_t = float("-inf")
        self._published: TelemetryRow | None = None
        self.ended = False

    # ------------------------------------------------------------- tick thread
    def row(self, row: TelemetryRow) -> None:
        self.fold.row = row
        if row.t_s < self._next_row_t - 1e-6:  # frame times carry float error (0.7500000000000001)
            return
        self._next_row_t = row.t_s + ROW_PERIOD_S
        self._publish_row(row)

    def _publish_row(self, row: TelemetryRow) -> None:
        self._published = row
        runner = self.session.runner
        if runner is not None:
            self._availability = runner.availability()
        self._state_doc = doc = self._doc()
        text = json.dumps({"type": "row", "wall_s": time.time(), "row": row_message(row), "state": doc},
                          allow_nan=False)
        self._rows.append(text)
        self._publish(text)

    def event(self, record: dict[str, Any]) -> None:
        row = self.fold.row
        if record.get("event") == "transition" and row is not None and row is not self._published:
            self._publish_row(row)  # the last row of a state (a detection's peak) is never thinned away
        self.fold.event(record)  # the run map reads the same view
        if record.get("event") == "run_ended":
            self.ended = True
            self._availability = dict.fromkeys(COMMAND_NAMES, "the run has ended")
        self._state_doc = doc = self._doc()
        text = json.dumps({"type": "event", "wall_s": time.time(), "event": record, "state": doc}, allow_nan=False)
        self._events.append(text)
        self._publish(text)
        if self.ended:
            self.close()

    def _doc(self) -> dict[str, Any]:
        doc = self.fold.doc(self._availability, read_only=self.read_only, live=self.live)
        doc["map"] = self.run_map.view(self.fold.row)
        doc["backend"] = self.run_map.backend_mark
        doc["control"] = self.control.doc()
        return doc

    def _publish(self, text: str | None) -> None:
        for loop, q in self._subscribers:
            try:
                loop.call_soon_threadsafe(_put, q, text)
            except RuntimeError:
                pass  # that client's loop is closed: the server is stopping

    def close(self) -> None:
        """End every subscriber's stream (the run ended, or the server stops)."""
        self._publish(END)

    # ------------------------------------------------------------- server thread
    def state(self, t_s: float | None = None) -> dict[str, Any]:
        return self._state_doc

    def graph(self) -> dict[str, Any]:
        return self._graph

    def history(self) -> dict[str, Any]:
        rows, events = list(self._rows), list(self._events)
        return {"live": True, "rows": [json.loads(r)["row"] for r in rows],
                "events": [json.loads(e)["event"] for e in events]}

    def subscribe(self) -> asyncio.Queue[str | None]:
        q: asyncio.Queue[str | None] = asyncio.Queue(maxsize=QUEUE_MAX)
        with self._lock:
            self._subscribers = (*self._subscribers, (asyncio.get_running_loop(), q))
        if self.ended:
            q.put_nowait(END)
        return q

    def unsubscribe(self, q: asyncio.Queue[str | None]) -> None:
        with self._lock:
            self._subscribers = tuple(s for s in self._subscribers if s[1] is not q)

    def command(self, name: Any, args: Any) -> Future[Any]:
        """Queue a command (ConfigError for a malformed one); the runner decides it at its next tick."""
        return self.session.command(name, args, source="console")


def _put(q: asyncio.Queue[str | None], text: str | None) -> None:
    if q.full():
        try:
            q.get_nowait()  # a slow client loses its oldest message, never the run its tick
        except asyncio.QueueEmpty:
            pass
    q.put_nowait(text)
