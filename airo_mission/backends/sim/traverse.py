"""The traverse model: does the robot get through a tee once the joint switches to angle control?

Decided once, at the switch to ANGLE mode, from physical conditions only
(documented in docs/simulator.md):

* head before the opening's edge (no contact loss yet) → *false trigger*: the
  joint cannot bend in the straight pipe; the robot jams;
* head past the edge by more than the tee's allowed travel → *late*: the head
  has passed the point where the cosine trajectory can still take the exit
  leg; it jams on the far edge. The allowed travel is the geometric window
  (``TeeConditions.window_m``: the head's centre before the exit leg's axis,
  Dp/2 past the edge) with no wall in front or when the head hangs in the
  opposite leg (course C); with a wall in front the head can push on the far
  wall and bend into the exit leg from anywhere up to the stall;
* traction (:mod:`.traction`): the wheel pairs in contact (two of three with
  nothing in front to push on) must deliver μ·N enough to push the front body
  round the corner and lift it up a climbing leg; μ is drawn per traverse;
* otherwise the robot *passes*.

A failure never shows as a flag: the plant jams (odometry stops advancing
while the wheels slip) and holds the joint straight (ψ2 stays away from ψ2d).
"""

from __future__ import annotations

from dataclasses import dataclass

from airo_mission.backends.sim.bend_load import TRAVERSE_LOAD_FRACTION
from airo_mission.backends.sim.course_geometry import TeeConditions
from airo_mission.backends.sim.traction import (
    Frictions,
    nominal_frictions,
    tee_normal_force_n,
    traction_budget,
)
from airo_mission.robot.params import RobotParams

__all__ = ["TraverseDecision", "decide_traverse", "allowed_travel_m", "TRAVERSE_LOAD_FRACTION"]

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


def decide_traverse(
    cond: TeeConditions,
    head_past_edge_m: float,
    robot: RobotParams,
    friction: float | Frictions | None = None,
    normal_force_n: float | None = None,
    torque_nm: float = -1.0,
) -> TraverseDecision:
    """The traverse outcome when angle control starts with the head ``head_past_edge_m`` past the edge.

    ``friction`` is this traverse's friction coefficients per material
    (:class:`.traction.Frictions`; one float: the same μ on every contact; the
    robot's nominal ones if None); ``normal_force_n`` the wheel pair's normal force
    at this tee (:func:`.traction.tee_normal_force_n` at ``torque_nm`` if None).
    """
    if head_past_edge_m < 0.0:
        return TraverseDecision(False, "false_trigger")
    if head_past_edge_m > allowed_travel_m(cond) + 1e-9:
        return TraverseDecision(False, "late")
    mus = nominal_frictions(robot) if friction is None else friction
    if not isinstance(mus, Frictions):
        mus = Frictions(mus, mus, mus)  # one μ on every contact
    n_pair = tee_normal_force_n(cond, robot, torque_nm) if normal_force_n is None else normal_force_n
    budget = traction_budget(cond, robot, mus.wheel, n_pair, torque_nm, sphere_friction=mus.sphere,
                             corner_friction=mus.corner)
    if not budget.sufficient:
        return TraverseDecision(False, "traction")
    return TraverseDecision(True, "passed")
