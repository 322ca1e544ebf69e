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

__all__ = ["EdgeGeometry", "edge_geometry", "released_share", "release_travel_m", "RollingEdge"]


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


ROLL_GRID_N = 2001
"""Points of the sphere's angle around the edge (0 … 90°) on which :class:`RollingEdge` tabulates the roll."""


class RollingEdge:
    """The sphere rolling over the edge while link 4 turns about the head joint (issue 28: link 4's rotation).

    Why: :class:`EdgeGeometry` moves the sphere's centre along the travel
    with the robot (sin β = y/Rr) and keeps the lever arm J → centre of the
    straight posture. The centre is on link 4, though: it stays L4 from the
    head joint J, which advances with the robot on the far wall, while the
    sphere keeps touching the edge. Both constraints together fix the roll:
    with A = Dp/2 + Hs/2 (J → edge across the pipe) and r the sphere's radius
    at the edge (Rr less the silicone's indentation, a declared unknown),

        centre − J = (A − r·cos β, sqrt(L4² − (A − r·cos β)²))   (w across, u along)
        y(β) = b0 + r·sin β − sqrt(L4² − (A − r·cos β)²),         b0 = sqrt(L4² − (A − r)²)

    y(0) = 0 (the centre over the edge), and the sphere leaves the edge at
    β = 90° after y(90°) = r + b0 − sqrt(L4² − A²) = 44.8 mm for AIRo-5.2 in
    a 4 in tee (the rigid sphere; 43.5 mm at the default 1 mm indentation),
    not Rr = 32.5 mm: as the sphere rises round the edge, link 4 turns
    towards the exit leg and pulls the centre back towards J. The released
    share ρ is :class:`EdgeGeometry`'s moment ratio with this lever arm,
    G(β) = (r_MC × ê)/(r_JC × ê). The indentation is taken over the whole
    roll (β = 0 included: it moves the start by ~0.2 mm, below what matters).
    """

    def __init__(self, robot: RobotParams, pipe_diameter_m: float = DEFAULT_PIPE_DIAMETER_M) -> None:
        hs = shaft_space_m(robot)
        l4 = robot.link4_length_m
        self.radius_m = robot.sphere_wheel_radius_m - robot.sphere_edge_indentation_m
        r = self.radius_m
        across = pipe_diameter_m / 2.0 + hs / 2.0
        self.beta_rad = np.linspace(0.0, math.pi / 2.0, ROLL_GRID_N)
        s, c = np.sin(self.beta_rad), np.cos(self.beta_rad)
        jc_w = across - r * c
        jc_u = np.sqrt(np.maximum(l4 * l4 - jc_w * jc_w, 0.0))
        b0 = math.sqrt(max(l4 * l4 - (across - r) ** 2, 0.0))
        self.travel_m = b0 + r * s - jc_u
        """y(β): the head's travel past the edge (the straight posture's centre) at each β of the grid."""
        mj_u = math.sqrt(max(robot.link3_length_m**2 - hs * hs, 0.0))
        about_j = jc_w * s + jc_u * c
        about_m = (jc_w - hs) * s + (jc_u + mj_u) * c
        g = about_m / about_j
        self.share = np.clip((g[0] - g) / (g[0] - g[-1]), 0.0, 1.0)
        """ρ(β): the share of the head's support released at each β of the grid."""

    @property
    def release_travel_m(self) -> float:
        """y(90°): the head's travel past the edge when the sphere leaves it."""
        return float(self.travel_m[-1])

    def released_share(self, travel_m: ArrayLike) -> NDArray[np.float64]:
        """ρ(y) for the head ``travel_m`` past the edge (0 before it, 1 once the sphere has left the edge)."""
        y = np.asarray(travel_m, dtype=float)
        return np.asarray(np.interp(y, self.travel_m, self.share, left=0.0, right=1.0), dtype=float)

