"""``straight``: drive ``distance_m`` by odometry with the middle joint under torque control."""

from __future__ import annotations

from typing import ClassVar

from airo_mission.backends.base import Command, Mode, SensorFrame
from airo_mission.engine.context import MissionContext, TickContext
from airo_mission.engine.status import RUNNING, Status
from airo_mission.engine.steps.base import ProgressWatch, StepBehaviour, StepSpec
from airo_mission.mission.model import StraightParams

__all__ = ["StraightBehaviour"]


class StraightBehaviour(StepBehaviour):
    """Torque control at τ3d presses the wheels on the wall (the paper's straight-pipe mode)."""

    Params: ClassVar[type[StraightParams]] = StraightParams
    kind: ClassVar[str] = "straight"
    spec: ClassVar[StepSpec] = StepSpec(success="done", failures=("stalled",))

    def __init__(self, params: StraightParams, step_index: int, mission_ctx: MissionContext) -> None:
        super().__init__(params, step_index, mission_ctx)
        self.distance_m = params.distance_m
        self.command = Command(
            Mode.TORQUE, torque_nm=self.torque_nm(params.torque_nm), wheel_speed_mps=self.speed_mps(params.speed_mps)
        )
        self.watch = ProgressWatch()
        self.start_m = 0.0

    def enter(self, ctx: TickContext) -> None:
        super().enter(ctx)
        resumed = self.take_progress()  # a resumed run drives what remains: 8 m of 15 m done → 7 m more
        self.start_m = ctx.odometry_m - (resumed.done_m if resumed is not None else 0.0)
        self.watch.reset(ctx.t_s, ctx.odometry_m, 1.0)

    def update(self, frame: SensorFrame, ctx: TickContext) -> tuple[Status, Command]:
        odo = frame.odometry_m
        if odo - self.start_m >= self.distance_m:
            return self.succeed("done", f"drove {odo - self.start_m:.3f} m"), self.command
        if self.watch.stalled(ctx.t_s, odo):
            return (
                self.fail("stalled", f"no odometry progress for 1 s after {odo - self.start_m:.3f} m"),
                self.command,
            )
        return RUNNING, self.command
