"""Injected clocks: simulated time for simulated backends, a drift-free wall schedule for robots.

The runner asks only ``now()`` and ``sleep_until(t)``. :class:`SimClock` jumps
to the requested time at once (a dry-run runs as fast as the CPU allows);
:class:`WallClock` sleeps until ``start + k·period`` so small delays do not
accumulate, and counts overruns (ticks that started late).
"""

from __future__ import annotations

import abc
import time
from collections.abc import Callable
from datetime import UTC, datetime

__all__ = ["Clock", "SimClock", "WallClock", "utc_now"]


class Clock(abc.ABC):
    """Time source of the runner loop [s]."""

    #: Ticks whose deadline had already passed when ``sleep_until`` was called.
    overruns: int = 0

    @abc.abstractmethod
    def now(self) -> float: ...

    @abc.abstractmethod
    def sleep_until(self, t_s: float) -> None: ...


class SimClock(Clock):
    """Simulated time: ``sleep_until`` advances the clock without waiting."""

    def __init__(self, start_s: float = 0.0) -> None:
        self._t_s = start_s
        self.overruns = 0

    def now(self) -> float:
        return self._t_s

    def sleep_until(self, t_s: float) -> None:
        if t_s > self._t_s:
            self._t_s = t_s


class WallClock(Clock):
    """Monotonic wall time; ``sleep_until`` waits, and counts a late call as an overrun.

    The runner computes deadlines as ``start + k·period`` (never ``last + period``),
    so the schedule does not drift when one tick runs long.
    """

    def __init__(
        self,
        monotonic: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self._monotonic = monotonic
        self._sleep = sleep
        self.overruns = 0

    def now(self) -> float:
        return self._monotonic()

    def sleep_until(self, t_s: float) -> None:
        remaining = t_s - self._monotonic()
        if remaining <= 0.0:
            self.overruns += 1
            return
        self._sleep(remaining)


def utc_now() -> str:
    """The wall-clock time as ISO 8601 UTC (the only wall-clock values of a run are these and wall_time_s)."""
    return datetime.now(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")
