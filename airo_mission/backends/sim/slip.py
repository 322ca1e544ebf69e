"""Wheel slip: the true distance driven differs from the wheel encoders' by a random fraction per drive.

The drive's odometry counts wheel revolutions × the nominal rolling radius.
What the robot really covers differs from that by a small fraction ε that
changes from one drive to the next: the loaded rubber of an omni-wheel rolls
on an effective radius between its free and its deflected radius (≈ 1–2 mm of
deflection on Rw = 30 mm at the working wall load, and the load shifts with
every start, direction change and pipe surface), and a rubber tyre carrying
traction creeps by ~1 % of the distance. Reversing under torque control is
worse: the pressing torque's zigzag loads the wheel pairs differently when
the traction reverses, so the reverse drives scatter about twice as much.

Model (docs/simulator.md): true displacement = encoder displacement × (1 + ε),
ε ~ N(0, σ) with σ = ``NoiseOptions.wheel_slip_sigma`` (1 % by default)
driving forward and :data:`REVERSE_SLIP_FACTOR` × σ reversing, clipped to
±3σ; zero mean because the encoder is calibrated on average. A new ε is drawn
each time the commanded non-zero wheel speed changes (sign or magnitude); a
stop (speed 0: brake, idle, watchdog) and a restart at the same speed keeps
the drive's ε, so a command delayed on the bus does not change the draws.

Draws come from the backend's one seeded generator, taken in fixed blocks of
:data:`BLOCK` at construction (and again after every :data:`BLOCK` drives), so
the sensor-noise draws that follow do not depend on how many drives a mission
makes. With ``wheel_slip_sigma = 0`` no draw is taken at all.
"""

from __future__ import annotations

import numpy as np

__all__ = ["WheelSlip", "REVERSE_SLIP_FACTOR", "SLIP_CLIP_SIGMAS", "BLOCK"]

REVERSE_SLIP_FACTOR = 2.0
"""Reverse drives (under torque control) scatter this much more than forward ones."""
SLIP_CLIP_SIGMAS = 3.0
"""ε is clipped to ± this many σ (no absurd drive from a far tail of the normal)."""
BLOCK = 64


class WheelSlip:
    """The slip fraction ε of the drive in progress, redrawn when the commanded speed changes."""

    def __init__(self, sigma: float, rng: np.random.Generator) -> None:
        self.sigma = float(sigma)
        self.rng = rng
        self._normals = rng.standard_normal(BLOCK) if self.sigma > 0.0 else np.zeros(0)
        self._i = 0
        self._speed_mps: float | None = None
        self.fraction = 0.0
        self.drives: list[dict[str, float]] = []
        """One entry per drive: ``t_s`` it started, commanded ``speed_mps``, its ``slip_fraction``."""

    def _normal(self) -> float:
        if self._i >= self._normals.shape[0]:
            self._normals = self.rng.standard_normal(BLOCK)
            self._i = 0
        w = float(self._normals[self._i])
        self._i += 1
        return w

    def fraction_for(self, t_s: float, speed_mps: float) -> float:
        """ε for driving at ``speed_mps`` from ``t_s`` (a new draw when the non-zero speed changed)."""
        if speed_mps == 0.0 or self.sigma <= 0.0 or speed_mps == self._speed_mps:
            return self.fraction
        self._speed_mps = speed_mps
        sigma = self.sigma * (REVERSE_SLIP_FACTOR if speed_mps < 0.0 else 1.0)
        eps = sigma * max(-SLIP_CLIP_SIGMAS, min(SLIP_CLIP_SIGMAS, self._normal()))
        self.fraction = eps
        self.drives.append({"t_s": t_s, "speed_mps": speed_mps, "slip_fraction": eps})
        return eps
