"""A stop that does not depend on the tick loop: a watchdog thread beside it.

The tick loop answers a stop request (Ctrl-C, SIGTERM) at its next tick,
within one period. A plugin that blocks inside a tick (a detector's
``update``, a step plugin, a capture run inline) would keep it from ever
answering, and only SIGKILL would end the process: no brake, no summary. The
watchdog polls, off the tick thread:

- a stop was requested and the run has not ended within ``stop_bound_s``
  (0.5 s): it takes the run over and ends it ``interrupted`` (exit 130/143);
- in real time (the wall clock), one tick has not returned within
  ``tick_deadline_s``: the call is abandoned and the run ends ``faulted``
  (``tick_overrun``, naming the node that was being ticked).

Taking over is the executor's own stop edge (BRAKE and the backend's safe
stop first, then the records: every open phase, attempt and step ended with
the reason, ``run_ended``), after which the runner ignores whatever the
abandoned tick does when (if) it returns: its events are dropped and it
sends nothing. Then ``on_takeover`` runs: the session writes the summary
there; a process whose signal handlers are the command line's
(:func:`~airo_mission.engine.signals.stop_on_signals`) then exits with the
run's code, whatever the blocked thread does.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Protocol

from airo_mission.engine.signals import StopRequest
from airo_mission.engine.state import RunState

__all__ = ["StopWatchdog", "STOP_BOUND_S", "POLL_S", "tick_deadline_s"]

#: How long the tick loop has to answer a stop before the watchdog takes over [s].
STOP_BOUND_S = 0.5
#: How often the watchdog looks [s].
POLL_S = 0.02


def tick_deadline_s(period_s: float) -> float:
    """One real-time tick's deadline: ten periods, at least 0.5 s (a loaded machine is not an overrun)."""
    return max(0.5, 10.0 * period_s)


class Watched(Protocol):
    """What the watchdog needs of the runner."""

    state: RunState
    stop: StopRequest
    #: ``time.perf_counter()`` when the running tick began (None between ticks)
    busy_since: float | None

    def take_over(self, why: str) -> bool: ...


class StopWatchdog:
    """The watchdog thread of one run (see the module docstring); ``close()`` when the run is over."""

    def __init__(
        self,
        runner: Watched,
        *,
        on_takeover: Callable[[], None],
        stop_bound_s: float = STOP_BOUND_S,
        tick_deadline_s: float | None = None,
    ) -> None:
        self.runner = runner
        self.on_takeover = on_takeover
        self.stop_bound_s = stop_bound_s
        self.tick_deadline_s = tick_deadline_s
        self.took_over: str | None = None
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="airo-stop-watchdog", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def close(self) -> None:
        self._done.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)

    def _watch(self) -> None:
        runner = self.runner
        asked_at: float | None = None
        while not self._done.wait(POLL_S):
            if runner.state.result is not None:
                return
            now = time.perf_counter()
            if runner.stop.requested and asked_at is None:
                asked_at = now
            why = self._overdue(now, asked_at)
            if why is not None and runner.take_over(why):
                self.took_over = why
                self.on_takeover()
                return

    def _overdue(self, now: float, asked_at: float | None) -> str | None:
        """Why the loop is overdue (None: it is not)."""
        if asked_at is not None and now - asked_at > self.stop_bound_s:
            return "stop"
        busy = self.runner.busy_since
        if self.tick_deadline_s is not None and busy is not None and now - busy > self.tick_deadline_s:
            return "overrun"
        return None
