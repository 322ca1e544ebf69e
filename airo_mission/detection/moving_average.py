"""The paper's T-branch detector: ψ2 against its running mean (eq. 18).

Δψ2,j = ψ2,j − (Σk=1..j ψ2,k)/j, where j counts samples since the approach
started; the test runs only from j ≥ min_samples (10 in the paper) and
triggers when Δψ2,j > threshold_deg (1.0° in the paper; "0.8° is acceptable,
lower triggers on noise"). The mean runs over every sample since the start,
so it is a running sum, O(1) per tick.
"""

from __future__ import annotations

import math
from typing import ClassVar

from pydantic import BaseModel, Field

from airo_mission.detection.base import Detection, Detector, DetectorParams, DetectorSample
from airo_mission.detection.budget import independent_threshold, moving_average_sigmas

__all__ = ["MovingAverageDetector", "MovingAverageParams"]


class MovingAverageParams(DetectorParams):
    threshold_deg: float = Field(1.0, gt=0, description="trigger when Δψ2 exceeds this")
    min_samples: int = Field(10, ge=1, description="test only from the j-th sample on")


class MovingAverageDetector(Detector):
    """Eq. (18): one-sided threshold on ψ2 minus its mean since the approach started."""

    Params: ClassVar[type[MovingAverageParams]] = MovingAverageParams
    name: ClassVar[str] = "moving_average"

    def __init__(self, params: MovingAverageParams) -> None:
        super().__init__(params)
        self._threshold_deg = float(params.threshold_deg)
        self._min_samples = int(params.min_samples)
        self._sum_deg = 0.0
        self._count = 0

    @classmethod
    def threshold_for_budget(cls, params: BaseModel, budget: float, samples: int, sigma_deg: float) -> BaseModel:
        """``threshold_deg`` from the budget: the tests Δψ2,j, j = min_samples..samples, are independent
        N(0, σ²(1 − 1/j)) under white noise (:func:`.budget.moving_average_sigmas`), so P(any) is exact."""
        p = MovingAverageParams.model_validate(params.model_dump())
        threshold = independent_threshold(budget, moving_average_sigmas(sigma_deg, samples, p.min_samples))
        # a noise-free channel (σ = 0) cannot false-trigger: keep the configured threshold
        return p if threshold <= 0 else p.model_copy(update={"threshold_deg": threshold})

    @property
    def samples(self) -> int:
        """j: samples seen since the last reset."""
        return self._count

    def reset(self) -> None:
        self._sum_deg = 0.0
        self._count = 0
        self.statistic = math.nan

    def update(self, sample: DetectorSample) -> Detection | None:
        psi2 = sample.psi2_deg
        self._count += 1
        self._sum_deg += psi2
        if self._count < self._min_samples:
            self.statistic = math.nan
            return None
        delta = psi2 - self._sum_deg / self._count  # eq. (18)
        self.statistic = delta
        if delta > self._threshold_deg:
            return Detection(sample.t_s, sample.odometry_m, delta, delta, self.name)
        return None
