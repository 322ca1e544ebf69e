"""Re-driving a fresh simulation to a checkpoint, so a resumed sim run goes on where it stopped.

A simulation cannot be told "the robot is 1.2 m in, past the first bend": its
state (where the head is, which tees were passed and how, the joint) comes
from driving there. The simulator is deterministic for a mission and seed, so
a silent run of the same mission (no files, no events) on the fresh backend
reaches the checkpoint's step and attempt with the physical state an
uninterrupted run has there; the resumed run then takes over the same
backend. Only for backends with ``simulated_time`` (it runs as fast as the
CPU allows); a real robot is simply where it stopped.
"""

from __future__ import annotations

from typing import Any

from airo_mission.backends.base import Backend
from airo_mission.engine.checkpoint import ResumeError
from airo_mission.engine.clock import SimClock
from airo_mission.engine.plan import make_plan
from airo_mission.engine.resume import ResumePoint
from airo_mission.engine.runner import Runner
from airo_mission.engine.safety import SensorCheckFault
from airo_mission.errors import BackendError, SensorFault
from airo_mission.mission.loader import LoadedMission

__all__ = ["catch_up"]


def catch_up(
    loaded: LoadedMission,
    backend: Backend,
    point: ResumePoint,
    *,
    detector_override: dict[str, dict[str, Any]] | None = None,
    seed: int | None = None,
) -> Runner:
    """Drive ``backend`` (opened here, left open) silently to the checkpoint; the silent runner.

    The resumed run takes the silent runner's torque filter state too, so its
    first ``tau3_filtered_nm`` is the uninterrupted run's.
    ResumeError when the silent run faults or ends before it gets there
    (e.g. a fault the mission injects into the simulator at an earlier time).
    """
    if not backend.simulated_time:
        raise ResumeError("catch_up re-drives simulated backends only")
    runner = Runner(make_plan(loaded, detector_override=detector_override), backend, clock=SimClock(), seed=seed)
    runner.target = (point.step, point.attempt)
    runner.start()
    if (point.step, point.attempt) == (0, 1):
        return runner  # resuming at the very start: nothing to re-drive
    try:
        while not runner.reached:
            if not runner.tick():
                raise ResumeError(
                    f"re-driving the simulation to checkpoint {point.checkpoint.seq} (step {point.step}, attempt "
                    f"{point.attempt}) ended first: {runner.result}: {runner.reason}"
                )
    except (SensorCheckFault, BackendError, SensorFault) as exc:
        raise ResumeError(
            f"re-driving the simulation to checkpoint {point.checkpoint.seq} faulted at t = {runner.ctx.t_s:.2f} s: {exc}"
        ) from None
    return runner
