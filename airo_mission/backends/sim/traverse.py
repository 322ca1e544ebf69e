"""The traverse model: does the robot get through a tee once the joint switches to angle control?

Decided once, at the switch to ANGLE mode, from physical conditions only
(documented in docs/simulator.md):

* head before the opening's edge (no contact loss yet) → *false trigger*: the
  joint cannot bend in the straight pipe; the robot jams;
* head past the edge by more than the tee's allowed travel → *late*: the head
  has passed the point where the cosine trajectory can still take the exit
  leg; it jams on the far edge. The allowed travel is the geometric window
  (``TeeConditions.window_m``) with no wall in front or when the head hangs
  in the opposite leg (course C); with a wall in front the head can push on
  the far wall and bend into the exit leg from anywhere up to the stall;
* traction: the wheels still in contact (two of three pairs with no wall in
  front) must lift the robot's weight up a climbing leg;
* otherwise the robot *passes*.

A failure never shows as a flag: the plant jams (odometry stops advancing
while the wheels slip) and holds the joint straight (ψ2 stays away from ψ2d).
"""

from __future__ import annotations

from dataclasses import dataclass

from airo_mission.backends.sim.contact_loss import GRAVITY_MPS2
from airo_mission.backends.sim.course_geometry import TeeConditions
from airo_mission.robot.params import RobotParams

__all__ = ["TraverseDecision", "decide_traverse", "allowed_travel_m", "TRAVERSE_LOAD_FRACTION"]

TRAVERSE_LOAD_FRACTION = 0.5
"""Share of τ3d the joint still carries while it bends through a tee (wheels kept pressed)."""


@dataclass(frozen=True, slots=True)
class TraverseDecision:
    passed: bool
    reason: str
    """``passed``, ``false_trigger``, ``late`` or ``traction``."""


def allowed_travel_m(cond: TeeConditions) -> float:
    """Head travel past the edge within which a switch still takes the exit leg."""
    if cond.wall_in_front and not cond.head_into_opposite_leg:
        return cond.stall_m
    return cond.window_m


def decide_traverse(cond: TeeConditions, head_past_edge_m: float, robot: RobotParams) -> TraverseDecision:
    """The traverse outcome when angle control starts with the head ``head_past_edge_m`` past the edge."""
    if head_past_edge_m < 0.0:
        return TraverseDecision(False, "false_trigger")
    if head_past_edge_m > allowed_travel_m(cond) + 1e-9:
        return TraverseDecision(False, "late")
    share = 1.0 if cond.wall_in_front else 2.0 / 3.0
    available_n = robot.max_continuous_traction_n * share
    required_n = cond.climb_fraction * robot.total_mass_kg * GRAVITY_MPS2
    if required_n > available_n:
        return TraverseDecision(False, "traction")
    return TraverseDecision(True, "passed")
