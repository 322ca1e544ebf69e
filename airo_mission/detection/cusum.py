"""One-sided CUSUM change detector on ψ2 with the noise level estimated online.

At contact loss the rubber of link 3's wheels restores and θ3 (so ψ2 = R2·θ3)
rises by about a degree and stays up (eq. 12, PHYSICS.md). That is a
persistent upward shift of the mean of a noisy series, the textbook case for
Page's CUSUM test, which is the sequential likelihood-ratio test for such a
shift: with z_j the standardised residual of ψ2 against its pre-junction
baseline,

    g_j = max(0, g_{j-1} + min(z_j, clip_sigma) − drift_sigma),  trigger when g_j > threshold_sigma.

``drift_sigma`` (k) is half the shift the test is tuned for, in σ units;
``threshold_sigma`` (h) sets the false-alarm rate (average run length
≈ exp(2k(h + 1.166))/(2k²) samples for white Gaussian noise). Unlike eq.
(18)'s fixed threshold in degrees, h is in units of the noise *measured on
this approach* (:class:`.robust.ChannelNoise`: median absolute deviation,
so spikes and drift do not fool it), and correlated noise widens σ by the
long-run factor sqrt((1 + ρ)/(1 − ρ)), and while σ rests on few samples by
the ratio of the Student-t to the normal quantile at the clip level.
Clipping each increment bounds what one spike can add.
"""

from __future__ import annotations

import math
from typing import ClassVar

from pydantic import Field

from airo_mission.detection.base import Detection, Detector, DetectorParams, DetectorSample
from airo_mission.detection.robust import ChannelNoise, student_threshold

__all__ = ["CusumDetector", "CusumParams"]


class CusumParams(DetectorParams):
    threshold_sigma: float = Field(3.0, gt=0, le=100, description="h: trigger when the CUSUM exceeds this [σ]")
    drift_sigma: float = Field(1.5, ge=0, le=20, description="k: reference drift, half the shift tuned for [σ]")
    clip_sigma: float = Field(4.0, gt=0, le=100, description="cap on one sample's standardised residual [σ]")
    min_samples: int = Field(20, ge=8, le=10_000, description="warm-up: samples before the test starts")
    baseline_samples: int = Field(40, ge=1, le=100_000, description="time constant of the baseline mean [samples]")
    guard_samples: int = Field(4, ge=0, le=100, description="lag between the baseline and the tested sample [samples]")
    window_samples: int = Field(100, ge=8, le=1000, description="samples in the noise estimate")
    sigma_floor_deg: float = Field(0.02, gt=0, le=10, description="lower bound on the estimated σ of ψ2")


class CusumDetector(Detector):
    """Page's one-sided CUSUM on standardised ψ2 residuals; σ and ρ estimated online."""

    Params: ClassVar[type[CusumParams]] = CusumParams
    name: ClassVar[str] = "cusum"

    def __init__(self, params: CusumParams) -> None:
        super().__init__(params)
        self._h = float(params.threshold_sigma)
        self._k = float(params.drift_sigma)
        self._c = float(params.clip_sigma)
        self._min = int(params.min_samples)
        self._noise = ChannelNoise(
            baseline_samples=params.baseline_samples,
            guard_samples=params.guard_samples,
            window_samples=params.window_samples,
            sigma_floor=params.sigma_floor_deg,
        )
        self._g = 0.0
        self.delta_psi2_deg = math.nan  # ψ2 against its lagged baseline; the statistic is the CUSUM in σ

    @property
    def sigma_deg(self) -> float:
        """The current noise estimate of ψ2 [deg]."""
        return self._noise.sigma

    @property
    def rho(self) -> float:
        """The current lag-1 correlation estimate of ψ2's noise."""
        return self._noise.rho

    def reset(self) -> None:
        self._noise.reset()
        self._g = 0.0
        self.statistic = math.nan
        self.delta_psi2_deg = math.nan

    def update(self, sample: DetectorSample) -> Detection | None:
        x = sample.psi2_deg
        if not math.isfinite(x):
            return None  # a lost sample carries no evidence either way
        noise = self._noise
        residual = noise.push(x)
        self.delta_psi2_deg = residual
        if noise.count < self._min:
            self.statistic = math.nan
            return None
        rho = noise.rho
        # long-run σ for correlated noise; widened like a Student-t quantile at
        # the clip level while σ rests on few samples
        widen = student_threshold(self._c, noise.dof) / self._c
        sigma = noise.sigma * math.sqrt((1.0 + rho) / (1.0 - rho)) * widen
        z = residual / sigma
        g = self._g + min(z, self._c) - self._k
        self._g = g = g if g > 0.0 else 0.0
        self.statistic = g
        if g > self._h:
            return Detection(sample.t_s, sample.odometry_m, residual, g, self.name)
        return None
