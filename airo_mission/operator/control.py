"""One commander at a time: the control lock of a run, shared by the terminal and every console session.

Holders are the interactive channels: ``keyboard`` (the terminal's live
view) and ``console <id>`` (one browser tab with the run's token; the page
sends its id). Watching needs nothing. A command from a channel that does
not hold control is refused ("control is held by …; take control first"),
except ``brake``: a stop never waits for a hand-over. When nobody holds
control, the first command takes it. Taking control from another holder is
an explicit hand-over (the console's "Take control" button, the terminal's
``c`` key); releasing it frees it. Operator scripts and the Python API
(``source`` ``script``/``api``) are not operators at a screen and are not
locked (a drill must run as written).

Every change of holder is a ``control_changed`` event (holder, previous, by)
and every command the lock refuses an ``operator_command`` event (accepted
false, the reason), so both reach ``events.jsonl`` and the report. Hand-overs
happen in the server's or the keyboard's thread; the events are emitted in
the tick thread, at the next row, through the step API (``ctx.event``), so
they carry that tick's time and place like every other event.
"""

from __future__ import annotations

import re
import threading
import weakref
from collections import deque
from typing import Any

__all__ = ["ControlLock", "control_for", "KEYBOARD", "console_holder", "UNLOCKED_SOURCES", "ALWAYS_ALLOWED"]

KEYBOARD = "keyboard"
#: command sources that are not a person at a screen: never locked
UNLOCKED_SOURCES = frozenset({"script", "api"})
#: commands anyone with the right to command may give, holder or not
ALWAYS_ALLOWED = frozenset({"brake"})
_CLIENT_ID = re.compile(r"^[A-Za-z0-9_-]{4,40}$")

_LOCKS: weakref.WeakKeyDictionary[Any, ControlLock] = weakref.WeakKeyDictionary()
_LOCKS_GUARD = threading.Lock()


def console_holder(client_id: str | None) -> str:
    """``console 3f2a9c`` for a page's id (the first 6 characters shown), ``console`` without a valid one."""
    if client_id and _CLIENT_ID.match(client_id):
        return f"console {client_id}"
    return "console"


class ControlLock:
    """Who holds control of one run; an observer that records hand-overs at the next row."""

    def __init__(self) -> None:
        self._guard = threading.Lock()
        self.holder = ""
        self._pending: deque[tuple[str, dict[str, Any]]] = deque()
        self.session: Any = None

    # ------------------------------------------------------------- any thread
    def check(self, who: str, command: str, args: dict[str, Any] | None = None) -> str | None:
        """None when ``who`` may give ``command`` now (taking a free lock); else the reason, recorded."""
        if who in UNLOCKED_SOURCES or command in ALWAYS_ALLOWED:
            return None
        with self._guard:
            if not self.holder:
                self._change(who, "first command")
                return None
            if self.holder == who:
                return None
            reason = f"control is held by {self.holder}; take control first (watching stays open)"
            self._pending.append(("operator_command", {
                "command": command, "args": dict(args or {}), "source": _source(who), "accepted": False,
                "reason": reason,
            }))
            return reason

    def take(self, who: str) -> bool:
        """``who`` takes control (an explicit hand-over when someone else held it); True if it changed."""
        with self._guard:
            if self.holder == who:
                return False
            self._change(who, "hand-over" if self.holder else "take")
            return True

    def release(self, who: str) -> bool:
        """The holder lets go (control is free); False when ``who`` did not hold it."""
        with self._guard:
            if self.holder != who:
                return False
            self._pending.append(("control_changed", {"holder": "", "previous": who, "by": "release"}))
            self.holder = ""
            return True

    def _change(self, who: str, by: str) -> None:
        self._pending.append(("control_changed", {"holder": who, "previous": self.holder, "by": by}))
        self.holder = who

    def doc(self) -> dict[str, Any]:
        return {"holder": self.holder}

    # ------------------------------------------------------------- tick thread
    def row(self, row: Any) -> None:
        """Emit what happened since the last row as events of this tick."""
        if not self._pending:
            return
        runner = getattr(self.session, "runner", None)
        ctx = getattr(runner, "ctx", None)
        if ctx is None:
            return
        while self._pending:
            name, data = self._pending.popleft()
            ctx.event(name, **data)


def _source(who: str) -> str:
    return "console" if who.startswith("console") else who


def control_for(session: Any) -> ControlLock:
    """The one lock of ``session`` (made and subscribed on first use; the terminal and the console share it)."""
    with _LOCKS_GUARD:
        lock = _LOCKS.get(session)
        if lock is None:
            lock = _LOCKS[session] = ControlLock()
            lock.session = session
            session.subscribe(lock)
        return lock
