"""Tee geometry → the conditions of the head's contact loss and of the traverse.

A tee gives the entry and exit legs and their inclinations. From them this
module builds the world directions of the legs (z up), the side of the pipe
the head presses on, and from that the robot's bending-plane frame of Fig. 6
(x across the pipe towards the p3 wheel's wall, y along the travel
direction). Gravity in that frame gives γ of eq. (7) and the fraction of g
that lies in the bending plane. Every number comes from the pipe file and the
robot parameters; nothing is set per course.

Posture rule (documented in docs/simulator.md): the head presses on the wall
on the exit side, so that it swings into the exit leg when it loses contact;
except when the robot comes out of a horizontal branch into a vertical main
line, where the zigzag settles with the head on the lower wall (the head's
weight), so that going *up* (course C) the head swings into the opposite,
downward leg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from airo_mission.backends.sim.edge_release import RollingEdge
from airo_mission.mission.pipe import PipeTee
from airo_mission.robot.geometry import DEFAULT_PIPE_DIAMETER_M
from airo_mission.robot.params import RobotParams
from airo_mission.robot.turn_path import FrontPairPath

__all__ = ["TeeConditions", "tee_conditions"]

Vec = tuple[float, float, float]


def _dot(a: Vec, b: Vec) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _leg(inclination_deg: float, heading: Vec) -> Vec:
    """Unit vector of a leg pitched by ``inclination_deg`` along a horizontal heading."""
    c, s = math.cos(math.radians(inclination_deg)), math.sin(math.radians(inclination_deg))
    return (heading[0] * c, heading[1] * c, s)


@dataclass(frozen=True, slots=True)
class TeeConditions:
    """What the plant needs to know about one tee."""

    gamma_deg: float
    """γ of eq. (7) in the bending plane."""
    gravity_scale: float
    """Fraction of g lying in the bending plane (0: tee in a horizontal plane)."""
    wall_in_front: bool
    head_into_opposite_leg: bool
    """The head swings into the leg opposite the exit (course C)."""
    turns: bool
    opening_m: float
    """Length of the opening along the path (the other leg's diameter)."""
    stall_m: float
    """Head travel past the opening's edge at which the head meets the far wall."""
    missed_m: float
    """Head travel past the edge at which, with no traverse under way and nothing in front, the robot has passed the
    branch: the opening (the window model) or the straight front pair at the mouth's far edge (the swept model)."""
    window_m: float
    """Head travel past the edge by which the head must start turning to take the exit leg."""
    release_travel_m: float
    """Head travel past the edge over which the sphere rolls off the edge (:mod:`.edge_release`), every route."""
    climb_fraction: float
    """sin of the exit leg's climb: the share of the robot's weight the traverse must lift."""
    entry_climb_sin: float = 0.0
    """sin of the entry leg's inclination along the travel (+ climbing, − descending)."""
    exit_climb_sin: float = 0.0
    """sin of the exit leg's inclination along the travel (+ climbing, − descending)."""
    rolling_edge: RollingEdge | None = None
    """The swept model's roll over the edge (its release share ρ(y)); None in the window model."""


def tee_conditions(tee: PipeTee, robot: RobotParams, pipe_diameter_m: float = DEFAULT_PIPE_DIAMETER_M) -> TeeConditions:
    """The contact-loss and traverse conditions of ``tee`` for ``robot`` in a pipe of ``pipe_diameter_m``."""
    d_in = _leg(tee.entry_inclination_deg, (1.0, 0.0, 0.0))
    if tee.turns:
        if abs(tee.entry_inclination_deg) > 45.0:
            d_out = _leg(tee.exit_inclination_deg, (1.0, 0.0, 0.0))
            # perpendicular to a steep entry: keep the horizontal part only
            d_out = (1.0, 0.0, 0.0) if abs(tee.exit_inclination_deg) < 45.0 else d_out
        else:
            d_out = (0.0, 1.0, 0.0) if abs(tee.exit_inclination_deg) < 45.0 else (
                0.0, 0.0, math.copysign(1.0, tee.exit_inclination_deg)
            )
    else:
        d_out = d_in
    plane_vertical = abs(d_in[2]) > 0.5 or abs(d_out[2]) > 0.5
    head: Vec = d_out if tee.turns else (0.0, 1.0, 0.0)
    opposite = False
    if tee.entry == "branch" and abs(d_in[2]) < 0.5 and plane_vertical and d_out[2] > 0.5:
        head = (0.0, 0.0, -1.0)  # zigzag settles with the head on the lower wall
        opposite = True
    x_axis = (-head[0], -head[1], -head[2])
    g_dir: Vec = (0.0, 0.0, -1.0)
    gx, gy = _dot(g_dir, x_axis), _dot(g_dir, d_in)
    scale = math.hypot(gx, gy)
    gamma = math.degrees(math.atan2(-gy, gx)) if scale > 1e-9 else 0.0
    rr = robot.sphere_wheel_radius_m
    dp = pipe_diameter_m
    # The head sphere has left the near edge once its centre is Rr past it
    # (edge_release). The turn must start before the head's centre passes
    # the exit leg's axis, half the opening (Dp/2) past the near edge: turned
    # later, the sphere swings onto the far half of the mouth, whose edge is
    # the far side of the same intersection curve, and is deflected along
    # the main line instead of into the exit. With a wall in front that far
    # side is a wall: the head pushes on it and the robot stalls with the
    # sphere at the wall (stall_m = Dp − Rr), so a later turn still passes.
    rolling: RollingEdge | None
    if robot.swept_turn_model:
        # derived instead (issue 28 item 1): the sphere leaves the edge when link 4, turning about the head
        # joint, has let it roll round it (edge_release.RollingEdge); a turn is late when the front pair
        # reaches the mouth's far edge before the bend lifts it in (robot/turn_path.FrontPairPath, checked by
        # the plant while the joint bends): the window is where even a straight front pair is past it
        rolling = RollingEdge(robot, dp)
        release = rolling.release_travel_m
        window = FrontPairPath(robot, dp).straight_limit_m()
        missed = window  # the head is in the exit leg by then; the front pair decides
    else:
        rolling = None
        missed = dp
        window = dp * robot.turn_window_diameter_fraction  # ½: a rule of thumb, a declared unknown
        release = rr * robot.release_travel_sphere_fraction  # 1: the rigid sphere, a declared unknown
    climb = max(0.0, d_out[2]) if tee.turns else max(0.0, d_in[2])
    return TeeConditions(
        gamma_deg=gamma,
        gravity_scale=scale,
        wall_in_front=tee.wall_in_front,
        head_into_opposite_leg=opposite,
        turns=tee.turns,
        opening_m=dp,
        stall_m=dp - rr,
        missed_m=missed,
        window_m=window,
        release_travel_m=release,
        climb_fraction=climb,
        entry_climb_sin=d_in[2],
        exit_climb_sin=d_out[2],
        rolling_edge=rolling,
    )
