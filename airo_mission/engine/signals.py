"""Ctrl-C and SIGTERM as stop requests, installed only by the command line.

A handler only sets a flag; the runner checks it once per tick, brakes,
flushes and writes the summary. A second Ctrl-C raises KeyboardInterrupt in
case a backend call hangs. If the tick loop does not answer within 0.5 s (a
plugin blocks), the session's watchdog (engine/watchdog.py) brakes, records
and writes the summary itself, and — the process being the command line's,
:attr:`StopRequest.owns_process` — exits with the run's code. The previous
handlers are restored afterwards, so library users (campaigns, tests) never
get their signals changed.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

from airo_mission.exit_codes import ExitCode

__all__ = ["StopRequest", "stop_on_signals", "EXIT_SIGINT", "EXIT_SIGTERM"]

EXIT_SIGINT = int(ExitCode.SIGINT)
EXIT_SIGTERM = int(ExitCode.SIGTERM)


class StopRequest:
    """A flag the runner polls; ``signum`` says which signal asked (None = not asked)."""

    def __init__(self) -> None:
        self.signum: int | None = None
        #: the command line's signal handlers are installed: a run the watchdog had to end exits the process
        self.owns_process = False

    def request(self, signum: int) -> None:
        self.signum = signum

    @property
    def requested(self) -> bool:
        return self.signum is not None

    @property
    def exit_code(self) -> int:
        return EXIT_SIGTERM if self.signum == signal.SIGTERM else EXIT_SIGINT


@contextmanager
def stop_on_signals(stop: StopRequest, *, raise_at_once: bool = False) -> Iterator[StopRequest]:
    """Route SIGINT/SIGTERM to ``stop`` for the duration of the block (main thread only).

    A run polls the flag once per tick (a second Ctrl-C raises KeyboardInterrupt
    in case a backend call hangs). ``raise_at_once`` (a campaign, which waits on
    its workers rather than ticking) raises KeyboardInterrupt at the first
    signal to unwind the wait, and ignores later ones so the cleanup runs.
    """
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        if raise_at_once:
            if not stop.requested:
                stop.request(signum)
                raise KeyboardInterrupt
            return
        if signum == signal.SIGINT and stop.requested:
            raise KeyboardInterrupt  # second Ctrl-C: the user insists
        stop.request(signum)

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    stop.owns_process = not raise_at_once
    try:
        yield stop
    finally:
        stop.owns_process = False
        for sig, old in previous.items():
            signal.signal(sig, old)
