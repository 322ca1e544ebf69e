"""First-order RC low-pass filter, as the paper applies to τ3 (cutoff 1.36 Hz in Fig. 13)."""

from __future__ import annotations

import math

__all__ = ["RCFilter"]


class RCFilter:
    """Discrete RC low-pass: y += a·(x − y), a = dt/(RC + dt), RC = 1/(2π·fc).

    The first sample initialises the output, so the filter does not ramp up from zero.
    """

    __slots__ = ("_a", "_y")

    def __init__(self, cutoff_hz: float, dt_s: float) -> None:
        if cutoff_hz <= 0 or dt_s <= 0:
            raise ValueError("cutoff_hz and dt_s must be positive")
        rc_s = 1.0 / (2.0 * math.pi * cutoff_hz)
        self._a = dt_s / (rc_s + dt_s)
        self._y: float | None = None

    def reset(self) -> None:
        self._y = None

    def update(self, x: float) -> float:
        if self._y is None:
            self._y = x
        else:
            self._y += self._a * (x - self._y)
        return self._y

    @property
    def value(self) -> float | None:
        return self._y
