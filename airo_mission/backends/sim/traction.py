"""Traction through a tee: can the wheel pairs in contact push the robot round the corner?

When the head starts turning into the exit leg (the moment :mod:`.traverse`
decides a pending traverse), the drive must push the front body — link 3,
still along the entry leg, and link 4, the head, turning into the exit — round
the corner. What the wheels can deliver and what the bend-through needs
(docs/simulator.md, "Traction model"; the paper, section IV: with no wall in
front "the wheels cannot make contact with the inner wall of the pipe in front
of the robot, and thus cannot generate sufficient propulsive force"):

* available = μ × (wheel pairs in contact) × N_pair, where N_pair is the
  normal force the pressing torque τ3d puts on a wheel pair in the
  straight-pipe posture (eq. 10 with no in-plane gravity: 29.6 N at
  τ3d = −1 Nm) and the pairs are three when the head has a wall in front to
  push on, two otherwise (no wall in front, or the head hanging in the
  opposite leg, course C); capped by the drive's continuous traction;
* required = the corner resistance (only when the head has nothing to push
  on: with a wall in front the far wall takes the head's reaction and the
  sphere rolls along it) + the weight of the front body along the travel:
  M4·g·sin(exit climb) + M3·g·sin(entry climb) (climbing harder, descending
  helps; links 1–2 behind drive and carry themselves as in a straight pipe).

μ varies with the wall's surface (dust, moisture, scale): a lognormal around
the robot's nominal ``wheel_wall_friction_coefficient`` with σ(ln μ) =
``NoiseOptions.wall_friction_sigma_ln``, clipped to ±3σ, drawn once per
traverse decision. The draws come from a child stream spawned from the
backend's seeded generator (``Generator.spawn``: deterministic per seed, and
spawning consumes nothing from the parent), taken in blocks of :data:`BLOCK`;
so the placement, slip and sensor-noise draws are exactly those of a
simulator without the friction spread, and do not depend on how many
traverses a mission makes. With σ = 0 μ is the nominal value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from airo_mission.backends.sim.contact_loss import GRAVITY_MPS2, ContactLossInputs, ContactLossModel
from airo_mission.backends.sim.course_geometry import TeeConditions
from airo_mission.robot.params import RobotParams

__all__ = [
    "TractionBudget",
    "SurfaceFriction",
    "pressing_normal_force_n",
    "traction_budget",
    "pairs_in_contact",
    "FRICTION_CLIP_SIGMAS",
    "BLOCK",
    "PAIRS_WITH_WALL",
    "PAIRS_WITHOUT_WALL",
]

PAIRS_WITH_WALL = 3
"""Wheel pairs pushing during the bend-through when the head presses on a wall in front."""
PAIRS_WITHOUT_WALL = 2
"""With nothing in front the head's pair carries no load: two pairs push."""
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
        return self.available_n >= self.required_n


def pressing_normal_force_n(robot: RobotParams, torque_nm: float, pipe_diameter_m: float = 0.104) -> float:
    """N_pair: the wheel pair's normal force from the pressing torque (eq. 10, no in-plane gravity) [N]."""
    model = ContactLossModel(
        robot,
        ContactLossInputs(gamma_deg=0.0, gravity_scale=0.0, torque_nm=torque_nm, pipe_diameter_m=pipe_diameter_m),
    )
    return float(model.n3(np.zeros(1))[0])


def pairs_in_contact(cond: TeeConditions) -> int:
    """Wheel pairs that push during the bend-through (the head's only with a wall in front to push on)."""
    return PAIRS_WITH_WALL if cond.wall_in_front and not cond.head_into_opposite_leg else PAIRS_WITHOUT_WALL


def traction_budget(cond: TeeConditions, robot: RobotParams, friction: float, normal_force_n: float) -> TractionBudget:
    """Available vs required propulsive force of the bend-through at ``cond`` with friction coefficient ``friction``."""
    pairs = pairs_in_contact(cond)
    cap_n = robot.max_continuous_traction_n * pairs / PAIRS_WITH_WALL
    available = min(friction * pairs * normal_force_n, cap_n)
    corner = robot.traverse_corner_resistance_n if pairs == PAIRS_WITHOUT_WALL else 0.0
    weight = GRAVITY_MPS2 * (
        robot.link4_mass_kg * cond.exit_climb_sin + robot.link3_mass_kg * cond.entry_climb_sin
    )
    return TractionBudget(available, corner + weight)


class SurfaceFriction:
    """The wall's friction coefficient μ for each traverse, drawn from the backend's generator."""

    def __init__(self, nominal: float, sigma_ln: float, rng: np.random.Generator) -> None:
        self.nominal = float(nominal)
        self.sigma_ln = float(sigma_ln)
        # A child stream: the parent's (sensor noise, slip) draws are not shifted.
        self.rng = rng.spawn(1)[0]
        self._normals = self.rng.standard_normal(BLOCK) if self.sigma_ln > 0.0 else np.zeros(0)
        self._i = 0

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
