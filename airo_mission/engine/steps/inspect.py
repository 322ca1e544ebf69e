"""``inspect``: stop the wheels, hold the joint torque, dwell ``dwell_s`` (camera time)."""

from __future__ import annotations

from typing import ClassVar

from airo_mission.backends.base import Command, Mode, SensorFrame
from airo_mission.engine.context import MissionContext, TickContext
from airo_mission.engine.status import Status
from airo_mission.engine.steps.base import StepBehaviour, StepSpec
from airo_mission.mission.model import InspectParams

__all__ = ["InspectBehaviour"]


class InspectBehaviour(StepBehaviour):
    """Holds τ3d (wheels stay pressed on the wall) with the wheels stopped."""

    Params: ClassVar[type[InspectParams]] = InspectParams
    kind: ClassVar[str] = "inspect"
    spec: ClassVar[StepSpec] = StepSpec(success="done", failures=())

    def __init__(self, params: InspectParams, step_index: int, mission_ctx: MissionContext) -> None:
        super().__init__(params, step_index, mission_ctx)
        self.command = Command(Mode.TORQUE, torque_nm=self.torque_nm(), wheel_speed_mps=0.0)
        self.start_s = 0.0

    def enter(self, ctx: TickContext) -> None:
        super().enter(ctx)
        self.start_s = ctx.t_s
        ctx.event("inspection_started", label=self.params.label, dwell_s=self.params.dwell_s)

    def shift_time(self, dt_s: float) -> None:
        self.start_s += dt_s  # a hold does not count as dwell time

    def update(self, frame: SensorFrame, ctx: TickContext) -> tuple[Status, Command]:
        if ctx.t_s - self.start_s >= self.params.dwell_s - 1e-9:
            return self.succeed("done", f"inspected '{self.params.label}'"), self.command
        return Status.RUNNING, self.command
