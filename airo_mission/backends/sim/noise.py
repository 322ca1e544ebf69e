"""Sensor noise of the simulated robot, every draw from one seeded generator.

Potentiometers: white Gaussian noise (σ = 0.25° on ψ2 by default, PHYSICS.md),
optionally correlated (AR(1): e_k = a·e_{k-1} + sqrt(1 − a²)·σ·w_k, same
marginal σ), impulsive spikes (Poisson rate, random sign), a slow drift of
ψ2, and ADC quantisation. Odometry: a random walk whose step grows with the
distance driven (σ per metre). Draws are taken in fixed blocks so that the
same seed gives the same frames, however the run is sliced.
"""

from __future__ import annotations

import math

import numpy as np

from airo_mission.mission.model import NoiseOptions

__all__ = ["SensorNoise"]

_BLOCK = 1024


class SensorNoise:
    """Applies :class:`NoiseOptions` to true readings, one host sample at a time."""

    def __init__(self, options: NoiseOptions, rng: np.random.Generator, period_s: float) -> None:
        self.o = options
        self.rng = rng
        self.period_s = period_s
        self._ar1 = [0.0, 0.0]
        self._odo_error_m = 0.0
        self._normals = np.empty((0, 3))
        self._uniforms = np.empty((0, 2))
        self._i = 0
        self._scale = math.sqrt(1.0 - options.ar1_coefficient**2)
        self._spike_p = 1.0 - math.exp(-options.spike_rate_hz * period_s)

    def _draw(self) -> tuple[float, float, float, float, float]:
        if self._i >= self._normals.shape[0]:
            self._normals = self.rng.standard_normal((_BLOCK, 3))
            self._uniforms = self.rng.random((_BLOCK, 2))
            self._i = 0
        n = self._normals[self._i]
        u = self._uniforms[self._i]
        self._i += 1
        return float(n[0]), float(n[1]), float(n[2]), float(u[0]), float(u[1])

    def apply(self, t_s: float, psi1_deg: float, psi2_deg: float, moved_m: float) -> tuple[float, float, float]:
        """Noisy (ψ1, ψ2) and the odometry error so far, for one sample."""
        o = self.o
        w1, w2, w3, u1, u2 = self._draw()
        a = o.ar1_coefficient
        if a > 0.0:
            self._ar1[0] = a * self._ar1[0] + self._scale * o.psi1_sigma_deg * w1
            self._ar1[1] = a * self._ar1[1] + self._scale * o.psi2_sigma_deg * w2
            e1, e2 = self._ar1
        else:
            e1, e2 = o.psi1_sigma_deg * w1, o.psi2_sigma_deg * w2
        p1 = psi1_deg + e1
        p2 = psi2_deg + e2 + o.drift_deg_per_s * t_s
        if self._spike_p > 0.0 and u1 < self._spike_p:
            p2 += o.spike_amplitude_deg if u2 < 0.5 else -o.spike_amplitude_deg
        if o.adc_step_deg > 0.0:
            q = o.adc_step_deg
            p1 = round(p1 / q) * q
            p2 = round(p2 / q) * q
        self._odo_error_m += o.odometry_sigma_m_per_m * abs(moved_m) * w3
        return p1, p2, self._odo_error_m
