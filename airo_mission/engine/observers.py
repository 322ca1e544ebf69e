"""Small observer adapters the session registers (a bounded row buffer, an observer's event side only)."""

from __future__ import annotations

from collections import deque
from typing import Any

__all__ = ["RECENT_ROWS", "RowsInto", "EventsOnly"]


#: Telemetry rows a capture can look back on (20 s at 50 ms).
RECENT_ROWS = 400


class RowsInto:
    """Observer that keeps the newest rows in a bounded deque."""

    __slots__ = ("row",)

    def __init__(self, rows: deque[Any]) -> None:
        self.row = rows.append


class EventsOnly:
    """An observer's event side only (the live summary needs no row per tick)."""

    __slots__ = ("event",)

    def __init__(self, observer: Any) -> None:
        self.event = observer.event
