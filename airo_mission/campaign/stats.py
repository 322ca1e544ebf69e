"""Small statistics for campaign results: Wilson score intervals and percentiles.

The Wilson interval is used for every rate because campaigns often sit near
0% or 100% (courses with a wall in front), where the normal approximation
gives intervals outside [0, 1] or of zero width.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["Z_95", "wilson_interval", "rate", "median_p95"]

#: Two-sided 95% quantile of the standard normal distribution.
Z_95 = 1.959963984540054


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (successes out of n).

    With no observations the interval is the whole of [0, 1]: nothing is known.
    """
    if n < 0 or successes < 0 or successes > n:
        raise ValueError(f"need 0 <= successes <= n, got {successes}/{n}")
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / denom
    # Clamp rounding noise at the ends (0/n and n/n give exact 0 and 1 bounds).
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return (low, high)


def rate(successes: int, n: int) -> float | None:
    """successes / n, or None when there is nothing to count."""
    return successes / n if n else None


def median_p95(values: Sequence[float]) -> dict[str, float | None]:
    """``{"median", "p95"}`` of ``values`` (linear interpolation); None for an empty list."""
    if not values:
        return {"median": None, "p95": None}
    arr = np.asarray(values, dtype=float)
    return {"median": float(np.median(arr)), "p95": float(np.percentile(arr, 95))}
