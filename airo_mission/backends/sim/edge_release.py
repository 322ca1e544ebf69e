"""The head sphere rolling over the edge of the tee's intersection curve: how its support is lost.

Why this module exists: the paper's partial model (eqs 9-11) starts from a
head that loses its wall *at once*. A sphere of radius Rr does not: when its
centre reaches the edge of the opening it stays on the edge and rolls over
it as the robot drives on. In an equal tee the side opening's edge (main →
branch) and the branch mouth's edge (branch → main) are the same
intersection curve of two cylinders of equal radius; in the bending plane
it is a sharp 90° corner either way, and near that plane it curves away from
the head (ahead by z²/(2·Dp/2) at a lateral offset z), so the sphere touches
it at the bending plane's corner point until its centre is Dp/2 − Rr past
it. So the release below is the same for every route; routes differ only
by what their geometry gives (gravity, the wall in front).

Derivation (docs/simulator.md, "Contact release"), Fig. 6 frame with w
across the pipe towards the head's wall and u along the travel, origin at
the edge:

* With the sphere's centre y past the edge (0 ≤ y ≤ Rr) its contact is the
  edge point and the reaction N acts along the line edge → centre, at an
  angle β from the cross-pipe direction, sin β = y/Rr:
  ê = (−cos β, sin β).
* Link 4 is held on the edge quasi-statically (its free swing after eq. 9
  is hundreds of times faster than the centre's path around the edge at
  0.05 m/s: 265 rad/s² against v²/Rr ≈ 0.08 m/s²), so the spring torque τ4
  equals the reaction's moment about the head joint J:
  τ4 = N·(r_JC × ê), r_JC = (a, b) with a = Dp/2 − Rr + Hs/2 (the reach of
  the straight posture) and b = sqrt(L4² − a²).
* Links 3 and 4 together feel the reaction's moment about the middle joint
  M: M_head = N·(r_MC × ê) = τ4·G(β), G(β) = (r_MC × ê)/(r_JC × ê),
  r_MC = r_MJ + r_JC, r_MJ = (−Hs, L3·sin φ3). This moment is what eq. (10)
  carries as τ4 plus link 4's inertial reaction once the head is free.
  G(0) = (b + L3 sin φ3)/b ≈ 1.81 (reaction across the pipe), G(90°) =
  (a − Hs)/a ≈ 0.42: at β = 90° (y = Rr) the reaction pushes along the
  travel and the sphere leaves the edge.
* The released share of the head's support is
  ρ(y) = (G(0) − G(β(y))) / (G(0) − G(90°)), 0 at the edge, 1 at y = Rr:
  ≈ 6% after 11.4 mm, 17% after 25 mm, 56% after 32 mm: most of the
  release comes in the last few millimetres before the sphere leaves.

:mod:`.step_model` feeds ρ(v·t) into the partial model as a gradually
removed support: eq. (9) under the "held" reading is linear, so the drop of
n3 is the superposition of the model's response to a sudden loss, each
element dρ starting when it is released (a convolution).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from airo_mission.robot.geometry import DEFAULT_PIPE_DIAMETER_M, shaft_space_m
from airo_mission.robot.params import RobotParams

__all__ = ["EdgeGeometry", "edge_geometry", "released_share", "release_travel_m"]


class EdgeGeometry:
    """Lever arms of the head on the edge (Fig. 6 frame: w across towards the head's wall, u along the travel) [m]."""

    def __init__(self, robot: RobotParams, pipe_diameter_m: float = DEFAULT_PIPE_DIAMETER_M) -> None:
        hs = shaft_space_m(robot)
        self.sphere_radius_m = robot.sphere_wheel_radius_m
        self.a_m = pipe_diameter_m / 2.0 - robot.sphere_wheel_radius_m + hs / 2.0
        """Head joint → sphere centre, across the pipe (the straight posture's reach)."""
        self.b_m = math.sqrt(max(robot.link4_length_m**2 - self.a_m**2, 0.0))
        """Head joint → sphere centre, along the travel."""
        self.mj_w_m = -hs
        self.mj_u_m = math.sqrt(max(robot.link3_length_m**2 - hs * hs, 0.0))
        """Middle joint → head joint (link 3 spans Hs across the pipe)."""

    def moment_ratio(self, beta_rad: ArrayLike) -> NDArray[np.float64]:
        """G(β) = (r_MC × ê)/(r_JC × ê): the reaction's moment about the middle joint per unit τ4."""
        beta = np.asarray(beta_rad, dtype=float)
        s, c = np.sin(beta), np.cos(beta)
        a, b = self.a_m, self.b_m
        about_j = a * s + b * c
        about_m = (a + self.mj_w_m) * s + (b + self.mj_u_m) * c
        return np.asarray(about_m / about_j, dtype=float)


def edge_geometry(robot: RobotParams, pipe_diameter_m: float = DEFAULT_PIPE_DIAMETER_M) -> EdgeGeometry:
    return EdgeGeometry(robot, pipe_diameter_m)


def release_travel_m(robot: RobotParams) -> float:
    """Travel of the sphere's centre past the edge over which the support is lost: Rr."""
    return robot.sphere_wheel_radius_m


def released_share(
    travel_m: ArrayLike, robot: RobotParams, pipe_diameter_m: float = DEFAULT_PIPE_DIAMETER_M
) -> NDArray[np.float64]:
    """ρ(y): the share of the head's support gone with its centre ``travel_m`` past the edge (0 … 1)."""
    geo = EdgeGeometry(robot, pipe_diameter_m)
    y = np.asarray(travel_m, dtype=float)
    rr = geo.sphere_radius_m
    beta = np.arcsin(np.clip(y / rr, 0.0, 1.0))
    g0 = float(geo.moment_ratio(0.0))
    g90 = float(geo.moment_ratio(math.pi / 2.0))
    share = (g0 - geo.moment_ratio(beta)) / (g0 - g90)
    return np.asarray(np.where(y >= rr, 1.0, np.clip(share, 0.0, 1.0)), dtype=float)
