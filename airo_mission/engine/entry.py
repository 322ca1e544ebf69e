"""How a run begins: a fresh start into step 0, or a resume into a checkpoint's step.

The session decides (it knows about checkpoints and run directories); the
runner only carries it out at its first frame, so resume logic stays out of
the tick.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from airo_mission.engine.compiler import BEGIN
from airo_mission.engine.progress import Progress

__all__ = ["Entry"]


@dataclass
class Entry:
    """How a run begins: the trigger out of ``idle``, the first checkpoint, what a resume restores."""

    trigger: str = BEGIN
    reason: str = "mission started"
    #: ``run_started`` data, emitted by ``start()`` (None: a resumed run, it was emitted before)
    run_started: dict[str, Any] | None = None
    #: the event emitted at the first frame instead of ``mission_started`` (a resume), and its data
    event: str | None = None
    event_data: Callable[[], dict[str, Any]] | None = None
    t0_s: float | None = None
    entry_odometry_m: float | None = None
    #: rows already recorded and checkpoints already written (a resumed run goes on counting)
    tick: int = 0
    checkpoint_seq: int = 0
    #: (reason, step, attempt) of the checkpoint written at the first frame
    checkpoint: tuple[str, int, int] = ("started", 0, 1)
    #: step index → the ``started_s`` its ``step_entered`` reports (a resumed retry keeps its start)
    started_s: dict[int, float] = field(default_factory=dict)
    #: the τ3 filter's output to start from (a re-driven simulation hands its filter on)
    tau3_filtered_nm: float | None = None
    #: a resumed step's progress (None: entered afresh)
    progress: Progress | None = None
    #: the run's id (made once, by its first segment) and this segment's number (0 first, +1 per resume):
    #: every event record carries both, so readers can refuse mixed runs
    run_id: str | None = None
    segment: int = 0

    def stamp(self) -> dict[str, Any]:
        """The fields every event record of this segment carries."""
        return {} if self.run_id is None else {"run_id": self.run_id, "segment": self.segment}
