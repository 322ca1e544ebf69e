"""A debounced eq. (18): Δψ2 must stay above the threshold for several samples in a row.

The paper's detector (ψ2 minus its mean since the approach started, eq. 18)
fires on the first sample over the threshold, so a single spike on the
potentiometer is enough to switch to angle control in the straight pipe.
Contact loss is a step that *stays*: asking for ``consecutive_samples``
samples in a row over ``threshold_deg`` rejects isolated spikes at the price
of (consecutive_samples − 1) × 50 ms of latency. Small on purpose: it shows
what a detector plugin needs (a ``Params`` pydantic model, ``name``,
``reset()``, ``update()``), nothing more.
"""

from __future__ import annotations

import math
from typing import ClassVar

from pydantic import Field

from airo_mission.detection.base import Detection, Detector, DetectorParams, DetectorSample

__all__ = ["ConsecutiveDetector", "ConsecutiveParams"]


class ConsecutiveParams(DetectorParams):
    threshold_deg: float = Field(0.8, gt=0, le=90, description="Δψ2 over the running mean that counts [deg]")
    consecutive_samples: int = Field(2, ge=1, le=100, description="samples in a row over the threshold")
    min_samples: int = Field(10, ge=1, le=10_000, description="test only from the j-th sample on (eq. 18)")


class ConsecutiveDetector(Detector):
    """Eq. (18) with a run-length condition: ``consecutive_samples`` over ``threshold_deg``."""

    Params: ClassVar[type[ConsecutiveParams]] = ConsecutiveParams
    name: ClassVar[str] = "consecutive"

    def __init__(self, params: ConsecutiveParams) -> None:
        super().__init__(params)
        self._threshold_deg = float(params.threshold_deg)
        self._needed = int(params.consecutive_samples)
        self._min = int(params.min_samples)
        self._sum_deg = 0.0
        self._count = 0
        self._run = 0

    def reset(self) -> None:
        self._sum_deg = 0.0
        self._count = 0
        self._run = 0
        self.statistic = math.nan

    def update(self, sample: DetectorSample) -> Detection | None:
        psi2 = sample.psi2_deg
        if not math.isfinite(psi2):
            self._run = 0
            return None
        self._count += 1
        self._sum_deg += psi2
        if self._count < self._min:
            self.statistic = math.nan
            return None
        delta = psi2 - self._sum_deg / self._count  # eq. (18)
        self.statistic = delta
        self._run = self._run + 1 if delta > self._threshold_deg else 0
        if self._run >= self._needed:
            return Detection(sample.t_s, sample.odometry_m, delta, delta, self.name)
        return None
