"""Traction through a tee: can the wheel pairs push the robot round the corner?

When the head starts turning into the exit leg (the moment :mod:`.traverse`
decides a pending traverse), the drive must push the front body — link 3,
still along the entry leg, and link 4, the head, turning into the exit — round
the corner. Friction model: Coulomb, one coefficient μ for the rubber and
the spheres on the wall, drawn per traverse (docs/simulator.md, "Traction
model"); every force below is a contact force of the model:

* available = μ × 3 pairs × N, capped by the drive's continuous traction.
  All three omni-wheel pairs are still on the entry leg's walls (the front
  pair sits at the head joint, L4·sin φ4 ≈ 122 mm behind the head's centre).
  N is a pair's normal force from eq. (10): with a wall in front the turning
  head presses on it and the head spring keeps the straight-pipe pressing,
  n3 just as the head lets go (29.6 N at τ3d = −1 Nm); with nothing in front
  (or the head in the opposite leg, course C) the head spring presses
  nothing and the pairs carry the pressing torque alone, the settled n3
  without in-plane gravity, −τ3d/(L3·sin φ3) (10.1 N) — the paper's "the
  wheels cannot make contact with the inner wall of the pipe in front of the
  robot, and thus cannot generate sufficient propulsive force". Gravity
  across the pipe loads the lower wall's pairs and unloads the upper's by as
  much, so it leaves the sum alone;
* required = the weight of the front body along the travel,
  M4·g·sin(exit climb) + M3·g·sin(entry climb), + the sliding contacts: the
  tail sphere, pressed on its wall by its spring like the head
  (K·(Θnat − θ4)/(L4·sin φ4)), and the front body on the tee: moment balance
  of links 3–4 about the middle joint leaves the pressing share of τ3d
  (the joint carries their weight) on the inner corner through link 3 (arm
  L3·sin φ3) with nothing in front, on the far wall through the head (arm
  L3·sin φ3 + L4·sin φ4) with a wall in front; each slides with μ × its
  normal force; + ``traverse_corner_resistance_n`` with nothing in front,
  the one resistance not derived: **fitted** (docs/simulator.md, "Fitted
  parameters").

μ varies with the wall's surface (dust, moisture, scale): a lognormal around
the robot's nominal ``wheel_wall_friction_coefficient`` with σ(ln μ) =
``NoiseOptions.wall_friction_sigma_ln`` (fitted, like the corner drag),
clipped to ±3σ, drawn once per traverse decision. With one μ on every
contact, a level route's budget scales with μ and cannot fail on friction
alone; only the weight and the corner drag do not scale with it. The draws
come from a child stream spawned from the backend's seeded generator
(``Generator.spawn``: deterministic per seed, and spawning consumes nothing
from the parent), taken in blocks of :data:`BLOCK`; so the placement, slip
and sensor-noise draws are exactly those of a simulator without the friction
spread, and do not depend on how many traverses a mission makes. With σ = 0
μ is the nominal value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from airo_mission.backends.sim.bend_load import TRAVERSE_LOAD_FRACTION
from airo_mission.backends.sim.contact_loss import GRAVITY_MPS2, ContactLossInputs, ContactLossModel
from airo_mission.backends.sim.course_geometry import TeeConditions
from airo_mission.robot.geometry import straight_posture
from airo_mission.robot.params import RobotParams

__all__ = [
    "TractionBudget",
    "SurfaceFriction",
    "Frictions",
    "nominal_frictions",
    "pressing_normal_force_n",
    "tee_normal_force_n",
    "sphere_normal_force_n",
    "bend_reaction_n",
    "head_presses_a_wall",
    "traction_budget",
    "FRICTION_CLIP_SIGMAS",
    "BLOCK",
    "WHEEL_PAIRS",
]

WHEEL_PAIRS = 3
"""Omni-wheel pairs on the entry leg's walls when the head starts to turn."""
FRICTION_CLIP_SIGMAS = 3.0
BLOCK = 16


@dataclass(frozen=True, slots=True)
class TractionBudget:
    """Forces of the bend-through at one tee for one friction coefficient [N]."""

    available_n: float
    required_n: float

    @property
    def margin_n(self) -> float:
        return self.available_n - self.required_n

    @property
    def sufficient(self) -> bool:
        """The wheels push the front body round (required > 0) or brake it (required < 0: descending)."""
        return self.available_n >= abs(self.required_n)


def pressing_normal_force_n(robot: RobotParams, torque_nm: float, pipe_diameter_m: float = 0.104) -> float:
    """A pair's normal force in the straight pipe just as the head lets go (eq. 10, no in-plane gravity) [N]."""
    model = ContactLossModel(
        robot,
        ContactLossInputs(gamma_deg=0.0, gravity_scale=0.0, torque_nm=torque_nm, pipe_diameter_m=pipe_diameter_m),
    )
    return float(model.n3(np.zeros(1))[0])


def head_presses_a_wall(cond: TeeConditions) -> bool:
    """The turning head has a wall to press on: a wall in front, and the head not in the opposite leg."""
    return cond.wall_in_front and not cond.head_into_opposite_leg


def tee_normal_force_n(cond: TeeConditions, robot: RobotParams, torque_nm: float, pipe_diameter_m: float = 0.104) -> float:
    """N of a pair at the tee while the head turns [N]: eq. (10) with or without the head spring pressing."""
    if head_presses_a_wall(cond):
        return pressing_normal_force_n(robot, torque_nm, pipe_diameter_m)
    model = ContactLossModel(
        robot,
        ContactLossInputs(gamma_deg=0.0, gravity_scale=0.0, torque_nm=torque_nm, pipe_diameter_m=pipe_diameter_m),
    )
    return max(0.0, model.n3_final_n)


def sphere_normal_force_n(robot: RobotParams, pipe_diameter_m: float = 0.104) -> float:
    """A sphere's force on its wall from its spring: K·(Θnat − θ4)/(L4·sin φ4) [N] (the tail's, like the head's)."""
    p = straight_posture(robot, pipe_diameter_m=pipe_diameter_m)
    spring = robot.spring_stiffness_nm_per_rad * math.radians(robot.spring_natural_angle_deg - p.theta4_deg)
    return max(0.0, spring) / (robot.link4_length_m * math.sin(math.radians(p.phi4_deg)))


def bend_reaction_n(cond: TeeConditions, robot: RobotParams, torque_nm: float) -> float:
    """Where the bending front body bears on the tee [N] (≥ 0).

    Moment balance of links 3–4 about the middle joint: the joint carries the
    front body's weight (:func:`.bend_load.gravity_moment_nm`), so what the
    front body presses on the tee is the pressing share of τ3d the joint
    keeps while it bends (:data:`.bend_load.TRAVERSE_LOAD_FRACTION`), over
    its arm: link 3 on the inner corner (L3·sin φ3) with nothing in front,
    the head on the far wall (L3·sin φ3 + L4·sin φ4) with a wall in front.
    """
    p = straight_posture(robot)
    arm = robot.link3_length_m * math.sin(math.radians(p.phi3_deg))
    if head_presses_a_wall(cond):
        arm += robot.link4_length_m * math.sin(math.radians(p.phi4_deg))
    return TRAVERSE_LOAD_FRACTION * abs(torque_nm) / arm


def traction_budget(
    cond: TeeConditions, robot: RobotParams, friction: float, normal_force_n: float, torque_nm: float = -1.0,
    *, sphere_friction: float | None = None, corner_friction: float | None = None,
) -> TractionBudget:
    """Available vs required propulsive force of the bend-through at ``cond``.

    ``friction`` is the wheels' coefficient; the sliding sphere and the body on
    the corner take their own (``sphere_friction``, ``corner_friction``; the
    wheels' when None, the one-μ model that :mod:`airo_mission.calibration.traction` inverts).
    """
    mu_sphere = friction if sphere_friction is None else sphere_friction
    mu_corner = friction if corner_friction is None else corner_friction
    available = min(friction * WHEEL_PAIRS * normal_force_n, robot.max_continuous_traction_n)
    corner = 0.0 if head_presses_a_wall(cond) else robot.traverse_corner_resistance_n
    sliding = mu_sphere * sphere_normal_force_n(robot) + mu_corner * bend_reaction_n(cond, robot, torque_nm)
    weight = GRAVITY_MPS2 * (
        robot.link4_mass_kg * cond.exit_climb_sin + robot.link3_mass_kg * cond.entry_climb_sin
    )
    return TractionBudget(available, corner + sliding + weight)


@dataclass(frozen=True, slots=True)
class Frictions:
    """One traverse's friction coefficients, one per material pair (drawn independently)."""

    wheel: float
    """NBR omni-wheels on the wall: what propels (section II)."""
    sphere: float
    """Hand-cast silicone spheres sliding along the wall."""
    corner: float
    """The link body bearing on the tee's corner (or the head on the far wall)."""


def nominal_frictions(robot: RobotParams) -> Frictions:
    """The nominal coefficients: the wheels' μ and the other materials' as ratios of it (robot/provenance.py)."""
    mu = robot.wheel_wall_friction_coefficient
    return Frictions(mu, mu * robot.sphere_friction_ratio, mu * robot.corner_friction_ratio)


class SurfaceFriction:
    """The wall's friction coefficient μ for each traverse, drawn from the backend's generator."""

    def __init__(self, nominal: float, sigma_ln: float, rng: np.random.Generator) -> None:
        self.nominal = float(nominal)
        self.sigma_ln = float(sigma_ln)
        # A child stream: the parent's (sensor noise, slip) draws are not shifted.
        self.rng = rng.spawn(1)[0]
        self._normals = self.rng.standard_normal(BLOCK) if self.sigma_ln > 0.0 else np.zeros(0)
        self._i = 0

    def draw_materials(self, robot: RobotParams) -> Frictions:
        """The wheels', the sphere's and the corner's μ for the next traverse, independent draws.

        The wheels' draw is the one :meth:`draw` would give; the other two take
        the next normals of the same child stream, each around its own nominal.
        """
        wheel = self.draw()
        sphere = self.draw() * robot.sphere_friction_ratio
        return Frictions(wheel, sphere, self.draw() * robot.corner_friction_ratio)

    def draw(self) -> float:
        """μ for the next traverse."""
        if self.sigma_ln <= 0.0:
            return self.nominal
        if self._i >= self._normals.shape[0]:
            self._normals = self.rng.standard_normal(BLOCK)
            self._i = 0
        z = float(self._normals[self._i])
        self._i += 1
        z = max(-FRICTION_CLIP_SIGMAS, min(FRICTION_CLIP_SIGMAS, z))
        return self.nominal * math.exp(self.sigma_ln * z)
