"""``return``: drive back, to the entry (odometry 0 at the mission start) or by ``distance_m``."""

from __future__ import annotations

from typing import ClassVar

from airo_mission.backends.base import Command, Mode, SensorFrame
from airo_mission.engine.context import MissionContext, TickContext
from airo_mission.engine.status import RUNNING, Status
from airo_mission.engine.steps.base import ProgressWatch, StepBehaviour, StepSpec
from airo_mission.mission.model import ReturnParams

__all__ = ["ReturnBehaviour", "ReturnDrive", "ARRIVAL_TOLERANCE_M"]

#: How close to the target odometry counts as arrived.
ARRIVAL_TOLERANCE_M = 0.002


class ReturnDrive:
    """Reverse under torque control to an odometry target; shared with the abort-return state."""

    def __init__(self, torque_nm: float, speed_mps: float) -> None:
        self.command = Command(Mode.TORQUE, torque_nm=torque_nm, wheel_speed_mps=-abs(speed_mps))
        self.watch = ProgressWatch(direction=-1.0)
        self.target_m = 0.0

    def start(self, target_m: float, ctx: TickContext) -> None:
        self.target_m = target_m
        self.watch.reset(ctx.t_s, ctx.odometry_m, -1.0)

    def arrived(self, odometry_m: float) -> bool:
        return odometry_m <= self.target_m + ARRIVAL_TOLERANCE_M

    def stalled(self, t_s: float, odometry_m: float) -> bool:
        return self.watch.stalled(t_s, odometry_m)

    def shift_time(self, dt_s: float) -> None:
        self.watch.shift(dt_s)


class ReturnBehaviour(StepBehaviour):
    """Reverses until the target odometry; a stall fails the step."""

    Params: ClassVar[type[ReturnParams]] = ReturnParams
    kind: ClassVar[str] = "return"
    spec: ClassVar[StepSpec] = StepSpec(success="done", failures=("stalled",))

    def __init__(self, params: ReturnParams, step_index: int, mission_ctx: MissionContext) -> None:
        super().__init__(params, step_index, mission_ctx)
        self.drive = ReturnDrive(self.torque_nm(), self.speed_mps(params.speed_mps))

    def enter(self, ctx: TickContext) -> None:
        super().enter(ctx)
        resumed = self.take_progress()  # done_m: metres already reversed before the run was stopped
        if self.params.distance_m is not None:
            target = ctx.odometry_m + (resumed.done_m if resumed is not None else 0.0) - self.params.distance_m
        else:
            target = ctx.entry_odometry_m
        self.drive.start(target, ctx)

    def shift_time(self, dt_s: float) -> None:
        self.drive.shift_time(dt_s)

    def update(self, frame: SensorFrame, ctx: TickContext) -> tuple[Status, Command]:
        odo = frame.odometry_m
        if self.drive.arrived(odo):
            return self.succeed("done", f"back at {odo:.3f} m"), self.drive.command
        if self.drive.stalled(ctx.t_s, odo):
            return self.fail("stalled", f"no odometry progress for 1 s at {odo:.3f} m"), self.drive.command
        return RUNNING, self.drive.command
