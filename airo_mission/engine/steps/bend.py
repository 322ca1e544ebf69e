"""``bend``: roll to the bend's plane, then drive through it under torque control.

Phases: ``roll`` (wheels stopped, roll-rate command until |roll − plane_deg|
is within ``roll_tolerance_deg``), then ``drive`` (the bend's centre-line arc
length from the pipe file when the mission names one, else
DEFAULT_BEND_LENGTH_M). The k-th bend step is matched to the k-th bend
segment of the pipe.
"""

from __future__ import annotations

import math
from typing import ClassVar

from airo_mission.backends.base import Command, Mode, SensorFrame
from airo_mission.engine.context import MissionContext, TickContext
from airo_mission.engine.status import RUNNING, Status
from airo_mission.engine.steps.base import ProgressWatch, StepBehaviour, StepSpec
from airo_mission.mission.model import BendParams, step_kind
from airo_mission.mission.pipe import PipeBend

__all__ = ["BendBehaviour", "DEFAULT_BEND_LENGTH_M", "ROLL_RATE_DEG_S"]

#: Drive length through a bend when the pipe is not known (a 90° bend of radius ≈ 1.9 in).
DEFAULT_BEND_LENGTH_M = 0.3
#: Roll-rate command while aligning with the bend plane.
ROLL_RATE_DEG_S = 20.0
#: Extra time allowed for the roll beyond the ideal (180° / rate).
ROLL_SLACK_S = 5.0


def _wrap_deg(angle_deg: float) -> float:
    return (angle_deg + 180.0) % 360.0 - 180.0


class BendBehaviour(StepBehaviour):
    """Roll into the bend plane, then drive the arc length."""

    Params: ClassVar[type[BendParams]] = BendParams
    kind: ClassVar[str] = "bend"
    spec: ClassVar[StepSpec] = StepSpec(
        phases=("roll", "drive"),
        internal=(("rolled", "roll", "drive"),),
        success="done",
        failures=("roll_timeout", "stalled"),
    )

    def __init__(self, params: BendParams, step_index: int, mission_ctx: MissionContext) -> None:
        super().__init__(params, step_index, mission_ctx)
        self.length_m = self._pipe_length_m(mission_ctx) or DEFAULT_BEND_LENGTH_M
        torque = self.torque_nm(params.torque_nm)
        self.drive_command = Command(
            Mode.TORQUE, torque_nm=torque, wheel_speed_mps=self.speed_mps(params.speed_mps)
        )
        self._roll_commands = (
            Command(Mode.TORQUE, torque_nm=torque, roll_rate_deg_s=ROLL_RATE_DEG_S),
            Command(Mode.TORQUE, torque_nm=torque, roll_rate_deg_s=-ROLL_RATE_DEG_S),
        )
        self.roll_limit_s = 180.0 / ROLL_RATE_DEG_S + ROLL_SLACK_S
        self.watch = ProgressWatch()
        self.phase_start_s = 0.0
        self.start_m = 0.0

    def _pipe_length_m(self, mission_ctx: MissionContext) -> float | None:
        pipe = mission_ctx.pipe
        if pipe is None:
            return None
        k = sum(1 for s in mission_ctx.mission.steps[: self.index] if step_kind(s) == "bend")
        bends = [p for _, p in pipe.features if isinstance(p, PipeBend)]
        if k >= len(bends):
            return None
        return bends[k].radius_m * math.radians(bends[k].angle_deg)

    def shift_time(self, dt_s: float) -> None:
        super().shift_time(dt_s)
        self.phase_start_s += dt_s

    def enter_phase(self, phase: str, ctx: TickContext) -> None:
        super().enter_phase(phase, ctx)
        self.phase_start_s = ctx.t_s
        resumed = self.take_progress(phase)  # a resumed drive goes on with what remains of the arc
        self.start_m = ctx.odometry_m - (resumed.done_m if resumed is not None else 0.0)
        self.watch.reset(ctx.t_s, ctx.odometry_m, 1.0)

    def update(self, frame: SensorFrame, ctx: TickContext) -> tuple[Status, Command]:
        if self.phase == "roll":
            error = _wrap_deg(self.params.plane_deg - frame.roll_deg)
            if abs(error) <= self.params.roll_tolerance_deg:
                return self.succeed("rolled", f"roll {frame.roll_deg:.1f} deg"), self.drive_command
            if ctx.t_s - self.phase_start_s > self.roll_limit_s:
                return (
                    self.fail("roll_timeout", f"roll {frame.roll_deg:.1f} deg never reached {self.params.plane_deg} deg"),
                    self._roll_commands[0],
                )
            return RUNNING, self._roll_commands[0 if error > 0 else 1]
        odo = frame.odometry_m
        if odo - self.start_m >= self.length_m:
            return self.succeed("done", f"drove {odo - self.start_m:.3f} m through the bend"), self.drive_command
        if self.watch.stalled(ctx.t_s, odo):
            return self.fail("stalled", "no odometry progress for 1 s in the bend"), self.drive_command
        return RUNNING, self.drive_command
