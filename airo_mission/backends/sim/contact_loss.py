"""The head wheel's contact loss at a tee: the partial dynamic model (eqs 9-11).

When the head sphere leaves the wall, link 4 swings on its torsion spring
(eq. 9) and the normal force n3 on the wheel at p3 follows from link 3's
moment balance (eq. 10) with the traction force of eq. (11).

Reading of the equations (PHYSICS.md offers two):

* ``"held"`` (default): link 4's direction is held at the contact-loss
  posture in every trigonometric factor — φ4 in the gravity and traction
  terms, and θ4 = φ4 − φ3 (φ3 fixed) in eq. (10)'s coupling term — and τ4 in
  eq. (10) is the spring torque K·(Θnat − θ4) alone: θ4 moves only in the
  spring's linear torque. Eq. (9) is then a linear damped second-order system
  with a constant input, solved here *exactly* in closed form (two
  exponentials), so any time can be evaluated at the cost of a few array
  operations. It reproduces the paper's printed numbers within 5%
  (36.39 → 23.12 N at 0.2 s → 21.75 N, 90.7% of the drop by 0.2 s against
  35.5 → 22.2 → ≈ 21 N and 91%). Holding φ4 but letting θ4 move in the
  coupling term, as this module did before, gave 23.39 N (+5.4%) and 88.8%.
* ``"swinging"``: φ4 = φ3 + θ4 is updated as link 4 swings and τ4 includes
  the joint damper −D6·θ̇4. The gravity sine makes it nonlinear; it is
  integrated once with classical RK4 at 0.5 ms and interpolated.

K is used in Nm/rad inside the ODE. The traction term's sign in eq. (10) is
as printed (``traction_sign=+1``); ``-1`` gives the sign eq. (11) implies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from airo_mission.robot.geometry import DEFAULT_PIPE_DIAMETER_M, straight_posture
from airo_mission.robot.params import RobotParams

__all__ = ["Reading", "ContactLossInputs", "ContactLossModel", "euler_n3", "GRAVITY_MPS2"]

GRAVITY_MPS2 = 9.81
Reading = Literal["held", "swinging"]


@dataclass(frozen=True)
class ContactLossInputs:
    """Conditions of one contact loss.

    ``gamma_deg`` is γ of eq. (7): gravity is g·s·(cos γ, −sin γ) in the
    bending plane (x across the pipe towards the p3 wheel's wall, y along the
    travel direction), with ``gravity_scale`` s the fraction of g that lies
    in that plane (0 for a tee in a horizontal plane).
    """

    gamma_deg: float = 0.0
    gravity_scale: float = 1.0
    torque_nm: float = -1.0
    reading: Reading = "held"
    traction_sign: float = 1.0
    pipe_diameter_m: float = DEFAULT_PIPE_DIAMETER_M


@dataclass
class ContactLossModel:
    """n3(t) after contact loss at t = 0 for one robot and one set of conditions."""

    robot: RobotParams
    inputs: ContactLossInputs = field(default_factory=ContactLossInputs)

    def __post_init__(self) -> None:
        r, inp = self.robot, self.inputs
        posture = straight_posture(r, inp.torque_nm, inp.pipe_diameter_m)
        self.phi3_rad = math.radians(posture.phi3_deg)
        self.theta4_0_rad = math.radians(posture.theta4_deg)
        self.phi4_0_rad = math.radians(posture.phi4_deg)
        self.gamma_rad = math.radians(inp.gamma_deg)
        self.g_mps2 = GRAVITY_MPS2 * inp.gravity_scale
        self.k_nm_per_rad = r.spring_stiffness_nm_per_rad
        self.theta_nat_rad = math.radians(r.spring_natural_angle_deg)
        self.i4 = r.link4_inertia_kg_m2
        self.d6 = r.head_joint_damping_nms_per_rad
        m4, lg4 = r.link4_mass_kg, r.link4_cog_m
        self._m4_g_lg4 = m4 * self.g_mps2 * lg4
        # Closed form of eq. (9) under the "held" reading: I·θ̈ + D·θ̇ + K·θ = c.
        c = self.k_nm_per_rad * self.theta_nat_rad - self._m4_g_lg4 * math.sin(self.phi4_0_rad + self.gamma_rad)
        self.theta4_eq_rad = c / self.k_nm_per_rad
        disc = complex(self.d6 * self.d6 - 4.0 * self.i4 * self.k_nm_per_rad)
        sq = disc**0.5
        self._r1 = (-self.d6 + sq) / (2.0 * self.i4)
        self._r2 = (-self.d6 - sq) / (2.0 * self.i4)
        self._critical = abs(self._r1 - self._r2) < 1e-9 * abs(self._r1)
        self._x0 = self.theta4_0_rad - self.theta4_eq_rad
        self._grid: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None = None
        self.n3_initial_n = float(self.n3(0.0))
        self.n3_final_n = float(self._n3_settled())

    # ------------------------------------------------------------ eq. (9)

    def _theta4_held(self, t: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        x0 = self._x0
        if self._critical:
            r = self._r1.real
            e = np.exp(r * t)
            x = x0 * (1.0 - r * t) * e
            v = -x0 * r * r * t * e
            a = -x0 * r * r * (1.0 + r * t) * e
        else:
            r1, r2 = self._r1, self._r2
            ca = -r2 * x0 / (r1 - r2)
            cb = r1 * x0 / (r1 - r2)
            e1, e2 = np.exp(r1 * t), np.exp(r2 * t)
            x = (ca * e1 + cb * e2).real
            v = (ca * r1 * e1 + cb * r2 * e2).real
            a = (ca * r1 * r1 * e1 + cb * r2 * r2 * e2).real
        return self.theta4_eq_rad + x, v, a

    def _accel_swinging(self, th: float, om: float) -> float:
        spring = self.k_nm_per_rad * (self.theta_nat_rad - th)
        grav = self._m4_g_lg4 * math.sin(self.phi3_rad + th + self.gamma_rad)
        return (spring - self.d6 * om - grav) / self.i4

    def _swinging_grid(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        if self._grid is None:
            dt, t_end = 5e-4, 3.0
            n = int(t_end / dt) + 1
            ts = np.linspace(0.0, t_end, n)
            th = np.empty(n)
            om = np.empty(n)
            th[0], om[0] = self.theta4_0_rad, 0.0
            f = self._accel_swinging
            x, v = th[0], 0.0
            for i in range(1, n):  # classical RK4
                k1x, k1v = v, f(x, v)
                k2x, k2v = v + 0.5 * dt * k1v, f(x + 0.5 * dt * k1x, v + 0.5 * dt * k1v)
                k3x, k3v = v + 0.5 * dt * k2v, f(x + 0.5 * dt * k2x, v + 0.5 * dt * k2v)
                k4x, k4v = v + dt * k3v, f(x + dt * k3x, v + dt * k3v)
                x += dt / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x)
                v += dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
                th[i], om[i] = x, v
            acc = np.array([f(a, b) for a, b in zip(th, om, strict=True)])
            self._grid = (ts, th, om, acc)
        return self._grid

    def theta4(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """θ4, θ̇4, θ̈4 [rad, rad/s, rad/s²] at times t ≥ 0 after contact loss."""
        ts = np.maximum(np.asarray(t, dtype=float), 0.0)
        if self.inputs.reading == "held":
            return self._theta4_held(ts)
        grid_t, th, om, acc = self._swinging_grid()
        tc = np.minimum(ts, grid_t[-1])
        return np.interp(tc, grid_t, th), np.interp(tc, grid_t, om), np.interp(tc, grid_t, acc)

    # ------------------------------------------------------------ eqs (10), (11)

    def n3_from_state(
        self, th: NDArray[np.float64], om: NDArray[np.float64], acc: NDArray[np.float64], torque_nm: float | NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Eq. (10) with eq. (11) for a given link-4 state and middle-joint torque τ3."""
        r = self.robot
        held = self.inputs.reading == "held"
        # "held": link 4's direction is the contact-loss posture's in every trigonometric factor — φ4 in the
        # gravity and traction terms and θ4 = φ4 − φ3 (φ3 fixed) in eq. (10)'s coupling term alike; θ4 moves
        # only in the spring's linear torque. "swinging": the actual angles everywhere.
        phi4 = self.phi4_0_rad if held else self.phi3_rad + th
        trig_th = self.theta4_0_rad if held else th
        tau4 = self.k_nm_per_rad * (self.theta_nat_rad - th)
        if not held:
            tau4 = tau4 - self.d6 * om
        m4, lg4, l3 = r.link4_mass_kg, r.link4_cog_m, r.link3_length_m
        inertial = m4 * l3 * lg4 * (acc * np.cos(trig_th) - om * om * np.sin(trig_th))
        gravity = (r.link3_mass_kg * r.link3_cog_m + m4 * l3) * self.g_mps2 * math.sin(self.phi3_rad + self.gamma_rad)
        traction = (m4 * lg4 * (acc * np.cos(phi4) - om * om * np.sin(phi4)) + r.links_mass_kg * self.g_mps2 * math.sin(self.gamma_rad)) / 3.0
        total = tau4 - torque_nm + inertial + gravity + self.inputs.traction_sign * traction * l3 * math.cos(self.phi3_rad)
        return np.asarray(total / (l3 * math.sin(self.phi3_rad)), dtype=float)

    def n3(self, t: ArrayLike, torque_nm: float | None = None) -> NDArray[np.float64]:
        """n3 [N] at times t after contact loss (τ3 = τ3d unless given)."""
        th, om, acc = self.theta4(t)
        return self.n3_from_state(th, om, acc, self.inputs.torque_nm if torque_nm is None else torque_nm)

    def _n3_settled(self) -> float:
        if self.inputs.reading == "held":
            th = np.array(self.theta4_eq_rad)
            return float(self.n3_from_state(th, np.array(0.0), np.array(0.0), self.inputs.torque_nm))
        return float(self.n3(3.0))


def euler_n3(model: ContactLossModel, t_s: float, dt_s: float = 1e-4) -> float:
    """n3 at ``t_s`` by the paper's plain explicit Euler at ``dt_s`` (the benchmark's baseline)."""
    held = model.inputs.reading == "held"
    k, nat, d, i4 = model.k_nm_per_rad, model.theta_nat_rad, model.d6, model.i4
    mgl = model._m4_g_lg4
    sin_held = math.sin(model.phi4_0_rad + model.gamma_rad)
    phi3g = model.phi3_rad + model.gamma_rad
    th, om = model.theta4_0_rad, 0.0
    acc = 0.0
    for _ in range(int(round(t_s / dt_s))):
        grav = mgl * (sin_held if held else math.sin(phi3g + th))
        acc = (k * (nat - th) - d * om - grav) / i4
        th += om * dt_s
        om += acc * dt_s
    grav = mgl * (sin_held if held else math.sin(phi3g + th))
    acc = (k * (nat - th) - d * om - grav) / i4
    return float(model.n3_from_state(np.array(th), np.array(om), np.array(acc), model.inputs.torque_nm))
