"""What a live view shows, kept up to date by the run's observers at almost no cost per tick.

:class:`Snapshot` is an observer: ``row`` keeps a reference to the newest
row (nothing else per tick); ``event`` notes the few events a view needs
(the armed detector's threshold, the last fault, holds, the last operator
decision). A view reads it between ticks.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

__all__ = ["Snapshot", "status_line"]


class Snapshot:
    """The run as a person would follow it: newest row plus what recent events said."""

    def __init__(self, mission: str, kinds: list[str]) -> None:
        self.mission = mission
        self.kinds = kinds
        self.last_row: Any = None
        self.threshold: tuple[str, float] | None = None  # (name, value) of the armed detector's threshold
        self.detector = ""
        self.attempt = 0
        self.step: int | None = None
        self.fault = ""
        self.hold_reason = ""
        self.result = ""
        self.last_command = ""
        self.log: deque[str] = deque(maxlen=8)

    def row(self, row: Any) -> None:
        self.last_row = row

    def event(self, e: dict[str, Any]) -> None:
        name = e.get("event")
        if name in ("transition", "checkpoint", "phase_ended", "attempt_ended"):
            return
        if name == "step_entered":
            self.step, self.attempt = e.get("step"), int(e.get("attempt") or 1)
        elif name == "attempt_started":
            self.attempt = int(e.get("attempt") or self.attempt)
        elif name == "detector_armed":
            params = e.get("params") or {}
            self.detector = str(e.get("detector", ""))
            for key in ("threshold_deg", "threshold_sigma"):
                if isinstance(params.get(key), int | float):
                    self.threshold = (key, float(params[key]))
                    break
            else:
                self.threshold = None
        elif name in ("fault", "interrupted"):
            self.fault = f"{e.get('kind')}: {e.get('reason')}"
        elif name == "hold_started":
            self.hold_reason = str(e.get("reason", ""))
        elif name == "hold_ended":
            self.hold_reason = ""
        elif name == "operator_command":
            verdict = "accepted" if e.get("accepted") else f"refused: {e.get('reason')}"
            self.last_command = f"{e.get('command')} ({e.get('source')}) {verdict}"
        elif name == "run_ended":
            self.result = f"{e.get('result')} ({e.get('reason')})"
        t = e.get("t_s")
        self.log.append(f"{t:8.2f} s  {name}" if isinstance(t, int | float) else str(name))

    # ------------------------------------------------------------- views of it
    def signal(self) -> str:
        """ψ2's rise (or the detector's statistic) against the threshold, in the detector's units."""
        row = self.last_row
        if row is None or self.threshold is None or not math.isfinite(row.detector_statistic):
            return "detector not armed"
        name, value = self.threshold
        unit = "°" if name == "threshold_deg" else "σ"
        frac = max(0.0, min(1.0, row.detector_statistic / value)) if value > 0 else 0.0
        bar = "#" * round(frac * 20)
        return f"{self.detector} {row.detector_statistic:6.2f}{unit} / {value:.2f}{unit} [{bar:<20}]"


def status_line(snap: Snapshot, state: Any, overruns: int) -> str:
    """One line of the non-TTY status (``run`` without a terminal, ``--quiet``)."""
    row = snap.last_row
    if row is None:
        return f"{snap.mission}: starting"
    step = state.step
    where = f"step {step} {snap.kinds[step]}" if step is not None and 0 <= step < len(snap.kinds) else state.machine_state
    phase = f" {state.phase}" if state.phase else ""
    held = f" HELD ({state.hold_reason})" if state.held else ""
    fault = f" fault {snap.fault}" if snap.fault else ""
    return (f"{snap.mission}: t {row.t_s:7.2f} s  {where}{phase} attempt {state.attempt}  "
            f"{row.odometry_m:6.3f} m  {row.mode}  {snap.signal()}  overruns {overruns}{held}{fault}")
