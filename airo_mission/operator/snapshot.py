"""What a live view shows, kept up to date by the run's observers at almost no cost per tick.

:class:`Snapshot` is an observer: ``row`` keeps a reference to the newest
row (nothing else per tick); ``event`` feeds the run's one fold
(:class:`~airo_mission.engine.view.RunView`: the armed detector's threshold,
faults and stops, holds, the last operator decision) and a short log. A view
reads it between ticks.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

from airo_mission.engine.view import RunView

__all__ = ["Snapshot", "status_line"]


class Snapshot:
    """The run as a person would follow it: newest row plus the run's view (:class:`~airo_mission.engine.view.RunView`)."""

    def __init__(self, mission: str, kinds: list[str]) -> None:
        self.mission = mission
        self.kinds = kinds
        self.last_row: Any = None
        self.view = RunView(kinds, live=True)
        self.log: deque[str] = deque(maxlen=8)

    def row(self, row: Any) -> None:
        self.last_row = row

    def event(self, e: dict[str, Any]) -> None:
        self.view.event(e)
        name = e.get("event")
        if name in ("transition", "checkpoint", "phase_ended", "attempt_ended"):
            return
        t = e.get("t_s")
        self.log.append(f"{t:8.2f} s  {name}" if isinstance(t, int | float) else str(name))

    # ------------------------------------------------------------- what the view folded
    @property
    def step(self) -> int | None:
        step = self.view.current["step"]
        return step if isinstance(step, int) else None

    @property
    def attempt(self) -> int:
        return int(self.view.current["attempt"] or 0)

    @property
    def detector(self) -> str:
        return self.view.detector

    @property
    def threshold(self) -> tuple[str, float] | None:
        return self.view.threshold

    @property
    def fault(self) -> str:
        """The newest fault or stop, in the words every view uses (``engine/view.py`` ``describe``)."""
        return self.view.incidents[-1].text if self.view.incidents else ""

    @property
    def hold_reason(self) -> str:
        return self.view.hold_reason

    @property
    def last_command(self) -> str:
        return self.view.last_command

    @property
    def result(self) -> str:
        result = self.view.current["result"]
        return f"{result} ({self.view.end_reason})" if result else ""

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
