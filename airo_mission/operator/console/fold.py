"""What the console shows of a run, folded from its rows and events: the ``/api/state`` document.

The same fold serves a live run (fed by the session's observers in the tick
thread) and a finished one (fed from the run directory up to a chosen time),
so a review shows a run with the same eyes as the operator had.
"""

from __future__ import annotations

import math
from typing import Any

from airo_mission.engine.view import FAULT_EVENTS as VIEW_FAULT_EVENTS
from airo_mission.engine.view import STOP_EVENTS, RunView
from airo_mission.telemetry.channels import row_message
from airo_mission.telemetry.rows import TelemetryRow

__all__ = ["ConsoleFold", "FAULT_EVENTS", "COMMAND_NAMES"]

#: events the console lists under faults: the faults and the stops that are not a normal end (one set, engine/view.py)
FAULT_EVENTS = VIEW_FAULT_EVENTS | STOP_EVENTS
#: the buttons of the page, in its order (``note`` has no button)
COMMAND_NAMES = ("hold", "resume", "switch", "retry", "skip", "abort", "brake", "jog", "note")


class ConsoleFold:
    """Rows and events in, the state document out (``doc()``); the events go to the run's one fold (RunView)."""

    def __init__(self, mission: str, kinds: list[str]) -> None:
        self.mission = mission
        self.view = RunView(kinds, live=True)
        self.row: TelemetryRow | None = None

    def event(self, e: dict[str, Any]) -> None:
        self.view.event(e)

    @property
    def threshold(self) -> dict[str, Any] | None:
        t = self.view.threshold
        return None if t is None else {"name": t[0], "value": t[1]}

    def doc(self, availability: dict[str, str | None], *, read_only: bool, live: bool) -> dict[str, Any]:
        view = self.view
        s = view.current
        row = self.row
        return {
            "mission": self.mission,
            "kinds": view.kinds,
            "live": live,
            "read_only": read_only,
            "t_s": _finite(row.t_s) if row is not None else s["t_s"],
            "state": s["state"],
            "step": s["step"],
            "kind": s["kind"],
            "phase": s["phase"],
            "attempt": s["attempt"],
            "held": s["held"],
            "hold_reason": view.hold_reason,
            "distance_m": _finite(row.odometry_m) if row is not None else s["distance_m"],
            "mode": row.mode if row is not None else None,
            "speed_mps": _finite(row.speed_mps) if row is not None else None,
            "result": s["result"],
            "reason": view.end_reason,
            "faults": [i.text for i in view.incidents],
            "detector": view.detector,
            "threshold": self.threshold,
            "last_command": view.last_command,
            "availability": {name: availability.get(name) for name in COMMAND_NAMES},
            "row": row_message(row) if row is not None else None,
        }


def _finite(v: float) -> float | None:
    return v if math.isfinite(v) else None  # the document is JSON: no NaN
