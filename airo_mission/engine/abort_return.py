"""The ``aborting`` state of ``on_abort: return``: drive back to the entry, then stop.

Not a mission step (it has no index and no attempts); it reuses the return
step's reverse drive so both behave the same.
"""

from __future__ import annotations

from airo_mission.backends.base import Command, SensorFrame
from airo_mission.engine.compiler import RETURN_STALLED, RETURNED
from airo_mission.engine.context import TickContext
from airo_mission.engine.status import RUNNING, Outcome, Status
from airo_mission.engine.steps.return_ import ReturnDrive

__all__ = ["AbortReturn"]


class AbortReturn:
    """Reverse to the entry odometry under torque control; outcome ``returned`` or ``return_stalled``."""

    def __init__(self, torque_nm: float, speed_mps: float) -> None:
        self.drive = ReturnDrive(torque_nm, speed_mps)
        self.outcome: Outcome | None = None

    def enter(self, ctx: TickContext) -> None:
        self.outcome = None
        self.drive.start(ctx.entry_odometry_m, ctx)
        ctx.event("abort_return_started", target_m=self.drive.target_m)

    def shift_time(self, dt_s: float) -> None:
        self.drive.shift_time(dt_s)

    def can_retry(self) -> bool:
        return False

    def update(self, frame: SensorFrame, ctx: TickContext) -> tuple[Status, Command]:
        odo = frame.odometry_m
        if self.drive.arrived(odo):
            self.outcome = Outcome(RETURNED, f"back at the entry ({odo:.3f} m)")
            return Status.SUCCESS, self.drive.command
        if self.drive.stalled(ctx.t_s, odo):
            self.outcome = Outcome(RETURN_STALLED, f"return to the entry stalled at {odo:.3f} m", Status.FAILURE)
            return Status.FAILURE, self.drive.command
        return RUNNING, self.drive.command
