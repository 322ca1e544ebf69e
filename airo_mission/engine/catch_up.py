"""Re-driving a fresh simulation to a checkpoint, so a resumed sim run goes on where it stopped.

Used by the session before a resumed run's first tick (and by ``run --emulate
--resume`` for the emulator's simulator). It builds a silent runner of its
own; nothing here is imported by the runner.
"""

from __future__ import annotations

from typing import Any

from airo_mission.backends.base import Backend
from airo_mission.engine.checkpoint import ResumeError
from airo_mission.engine.clock import SimClock
from airo_mission.engine.entry import Entry
from airo_mission.engine.plan import make_plan
from airo_mission.engine.resume import ResumePoint
from airo_mission.engine.runner import Runner
from airo_mission.mission.loader import LoadedMission

__all__ = ["catch_up"]


class _Reached:
    """Observer of a silent catch-up run: has the checkpoint (step, attempt) been reached?"""

    def __init__(self, target: tuple[int, int]) -> None:
        self.target = target
        self.reached = False

    def event(self, record: dict[str, Any]) -> None:
        if record.get("event") == "checkpoint" and (record["resume_step"], record["resume_attempt"]) == self.target:
            self.reached = True


def catch_up(
    loaded: LoadedMission,
    backend: Backend,
    point: ResumePoint,
    *,
    detector_override: dict[str, dict[str, Any]] | None = None,
) -> float | None:
    """Re-drive a fresh simulation silently to the checkpoint; its τ3 filter output (None: no re-drive).

    A simulation cannot be placed mid-pipe: its state (where the head is,
    which tees were passed and how) comes from driving there. The simulator
    is deterministic for a mission and seed, so a silent run of the same
    mission on the same backend (opened here, left open) reaches the
    checkpoint's step and attempt with the physical state an uninterrupted
    run has there; the resumed run then takes over the backend, and its τ3
    filter starts from the silent run's. A ResumeError when the silent run
    ends or faults before it gets there.
    """
    if not backend.simulated_time:
        return None
    target = (point.step, point.attempt)
    reached = _Reached(target)
    silent = Runner(
        make_plan(loaded, detector_override=detector_override),
        backend,
        clock=SimClock(),
        observers=[reached],
        entry=Entry(run_started={}),
    )
    silent.start()
    if target == (0, 1):
        return None  # resuming at the very start: nothing to re-drive
    silent.run(until=lambda: reached.reached)
    if not reached.reached:
        cp = point.checkpoint
        raise ResumeError(
            f"re-driving the simulation to checkpoint {cp.seq} (step {point.step}, attempt {point.attempt}) "
            f"ended first at t = {silent.ctx.t_s:.2f} s: {silent.state.result}: {silent.state.reason}"
        )
    return silent.tau_filter.value
