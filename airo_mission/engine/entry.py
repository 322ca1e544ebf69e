"""How a run begins: a fresh start into step 0, or a resume into a checkpoint's step.

The session decides (it knows about checkpoints and run directories); the
runner only carries it out at its first frame, so resume logic stays out of
the tick.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from airo_mission.backends.base import Backend
from airo_mission.engine.compiler import BEGIN
from airo_mission.engine.frame_shift import FrameShift, ShiftedBackend
from airo_mission.engine.plan import Plan
from airo_mission.engine.progress import Progress
from airo_mission.engine.resume import RESUME, ResumePoint, resumed_plan

__all__ = ["Entry", "resumed_entry"]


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


def resumed_entry(
    point: ResumePoint, plan: Plan, backend: Backend, *, mission: str, seed: int | None, run_id: str, segment: int
) -> tuple[Entry, Plan, ShiftedBackend]:
    """How a resumed run begins: into the node its plan names, its frames shifted to go on from the record.

    Returns the entry, the plan with the ``resume`` transition, and the
    backend wrapped in the frame shift; the ``resumed`` event's data is
    computed at the first frame (the shift is fixed there).
    """
    cp, rp = point.checkpoint, point.plan
    out = resumed_plan(plan, rp.step, rp.attempt, rp.progress)
    started = rp.started_s if rp.progress is not None else cp.resume_started_s
    shift = FrameShift(point.last_t_s, float(getattr(backend, "period_s", 0.05)))
    shifted = ShiftedBackend(backend, shift)

    def resumed() -> dict[str, Any]:
        return {
            "mission": mission,
            "seed": seed,
            **point.record(),
            "t0_s": cp.t0_s,
            "entry_odometry_m": cp.entry_odometry_m,
            "rows": point.rows,
            "reason": cp.reason,
            "time_offset_s": shift.time_offset_s if shift.time_offset_s is not None else 0.0,
            "caught_up": shifted.simulated_time,
            "set_aside": [list(p) for p in point.set_aside],
        }

    goes_on = rp.progress is not None or cp.reason == "retry"
    where = f" ({rp.progress.phase or 'step'} {rp.progress.done_m:.3f} m in)" if rp.progress is not None else ""
    entry = Entry(
        trigger=RESUME,
        reason=f"resumed from checkpoint {cp.seq} at step {rp.step}, attempt {rp.attempt}{where}",
        event="resumed",
        event_data=resumed,
        t0_s=cp.t0_s,
        entry_odometry_m=cp.entry_odometry_m,
        tick=rp.stopped_ticks,
        checkpoint_seq=cp.seq,
        checkpoint=("resumed", rp.step, rp.attempt),
        started_s={rp.step: started} if goes_on and started is not None else {},
        progress=rp.progress,
        run_id=run_id,
        segment=segment,
    )
    return entry, out, shifted
