"""What the console shows of a run, folded from its rows and events: the ``/api/state`` document.

The same fold serves a live run (fed by the session's observers in the tick
thread) and a finished one (fed from the run directory up to a chosen time),
so a review shows a run with the same eyes as the operator had.
"""

from __future__ import annotations

import math
from typing import Any

from airo_mission.telemetry.channels import StateTracker, row_message
from airo_mission.telemetry.rows import TelemetryRow

__all__ = ["ConsoleFold", "FAULT_EVENTS", "COMMAND_NAMES"]

#: events the console lists under faults (and stops that are not a normal end)
FAULT_EVENTS = frozenset({"fault", "interrupted", "operator_brake", "hold_timeout", "frames_lost",
                          "brake_send_failed", "safe_stop_failed", "recording_failed"})
#: the buttons of the page, in its order (``note`` has no button)
COMMAND_NAMES = ("hold", "resume", "switch", "retry", "skip", "abort", "brake", "jog", "note")


class ConsoleFold:
    """Rows and events in, the state document out (``doc()``)."""

    def __init__(self, mission: str, kinds: list[str]) -> None:
        self.mission = mission
        self.tracker = StateTracker(kinds)
        self.row: TelemetryRow | None = None
        self.faults: list[str] = []
        self.hold_reason = ""
        self.detector = ""
        self.threshold: dict[str, Any] | None = None
        self.reason = ""
        self.last_command = ""

    def event(self, e: dict[str, Any]) -> None:
        self.tracker.event(e)
        name = e.get("event")
        if name in FAULT_EVENTS:
            self.faults.append(f"{name}: {e.get('reason') or e.get('error') or e.get('kind') or ''}".rstrip(": "))
            del self.faults[:-20]
        elif name == "hold_started":
            self.hold_reason = str(e.get("reason", ""))
        elif name == "hold_ended":
            self.hold_reason = ""
        elif name == "detector_armed":
            self.detector = str(e.get("detector", ""))
            params = e.get("params") or {}
            self.threshold = None
            for key in ("threshold_deg", "threshold_sigma"):
                if isinstance(params.get(key), int | float):
                    self.threshold = {"name": key, "value": float(params[key])}
                    break
        elif name == "operator_command":
            verdict = "accepted" if e.get("accepted") else f"refused: {e.get('reason')}"
            self.last_command = f"{e.get('command')} ({e.get('source')}) {verdict}"
        elif name == "run_ended":
            self.reason = str(e.get("reason", ""))

    def doc(self, availability: dict[str, str | None], *, read_only: bool, live: bool) -> dict[str, Any]:
        s = self.tracker.current
        row = self.row
        return {
            "mission": self.mission,
            "kinds": self.tracker.kinds,
            "live": live,
            "read_only": read_only,
            "t_s": _finite(row.t_s) if row is not None else s["t_s"],
            "state": s["state"],
            "step": s["step"],
            "kind": s["kind"],
            "phase": s["phase"],
            "attempt": s["attempt"],
            "held": s["held"],
            "hold_reason": self.hold_reason,
            "distance_m": _finite(row.odometry_m) if row is not None else s["distance_m"],
            "mode": row.mode if row is not None else None,
            "speed_mps": _finite(row.speed_mps) if row is not None else None,
            "result": s["result"],
            "reason": self.reason,
            "faults": list(self.faults),
            "detector": self.detector,
            "threshold": self.threshold,
            "last_command": self.last_command,
            "availability": {name: availability.get(name) for name in COMMAND_NAMES},
            "row": row_message(row) if row is not None else None,
        }


def _finite(v: float) -> float | None:
    return v if math.isfinite(v) else None  # the document is JSON: no NaN
