"""A detector's threshold from a false-trigger budget per approach.

A map-aware T-branch step arms its detector only inside a window around the
junction the pipe map expects (docs/detection.md, "Map-aware T-branch"), so
the number of samples it tests on one approach is known before it starts:
window length / speed / 0.05 s. A budget β (``false_trigger_budget``, e.g.
0.01) on the probability of *any* false trigger over those samples then fixes
the threshold, instead of a fixed number in degrees or σ that means a
different false-trigger rate at every speed and window.

Two cases, each exact or conservative for white Gaussian noise of the pots
(the simulator's, docs/simulator.md "Noise and determinism"):

* **independent tests** with known standard deviations s_j (the moving
  average of eq. 18): P(any) = 1 − Π_j (1 − Q(T/s_j)), solved for T;
* **correlated tests** (overlapping matched filters): the union bound
  P(any) ≤ m·Q(z) over the m tests, so z = Q⁻¹(β/m) — conservative, since
  correlated tests cross together more often than independent ones.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from statistics import NormalDist

__all__ = [
    "BudgetError",
    "SAMPLE_PERIOD_S",
    "gaussian_tail",
    "armed_samples",
    "any_trigger_probability",
    "independent_threshold",
    "union_threshold_sigma",
    "moving_average_sigmas",
]

SAMPLE_PERIOD_S = 0.05
"""One detector sample per engine tick (50 ms)."""

_NORMAL = NormalDist()


class BudgetError(ValueError):
    """A detector cannot set its threshold from a false-trigger budget (or the budget is impossible)."""


def gaussian_tail(z: float) -> float:
    """Q(z) = P(N(0, 1) > z)."""
    return 0.5 * math.erfc(z / math.sqrt(2.0))


def armed_samples(window_m: float, speed_mps: float, period_s: float = SAMPLE_PERIOD_S) -> int:
    """Samples a detector sees while the robot crosses ``window_m`` at ``speed_mps`` (rounded up)."""
    if window_m <= 0 or speed_mps <= 0 or period_s <= 0:
        raise BudgetError(f"window {window_m} m at {speed_mps} m/s every {period_s} s gives no samples")
    return max(1, math.ceil(window_m / speed_mps / period_s - 1e-9))


def any_trigger_probability(threshold: float, sigmas: Sequence[float]) -> float:
    """P(at least one of independent N(0, s_j²) tests exceeds ``threshold``); s_j = 0 never does."""
    log_none = 0.0
    for s in sigmas:
        if s > 0:
            log_none += math.log1p(-gaussian_tail(threshold / s))
    return -math.expm1(log_none)


def independent_threshold(budget: float, sigmas: Sequence[float]) -> float:
    """The smallest threshold whose :func:`any_trigger_probability` is at most ``budget`` (bisection)."""
    if not 0.0 < budget < 1.0:
        raise BudgetError(f"a false-trigger budget is a probability in (0, 1), got {budget}")
    top = max((s for s in sigmas if s > 0), default=0.0)
    if top == 0.0:
        return 0.0
    lo, hi = 0.0, 40.0 * top
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if any_trigger_probability(mid, sigmas) > budget:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12 * top:
            break
    return hi


def union_threshold_sigma(budget: float, tests: int) -> float:
    """z with ``tests``·Q(z) = ``budget``: a conservative level for ``tests`` correlated N(0, 1) tests."""
    if not 0.0 < budget < 1.0:
        raise BudgetError(f"a false-trigger budget is a probability in (0, 1), got {budget}")
    return _NORMAL.inv_cdf(1.0 - budget / max(1, tests))


def moving_average_sigmas(sigma_deg: float, samples: int, min_samples: int) -> list[float]:
    """Standard deviations of eq. (18)'s Δψ2,j = ψ2,j − mean(ψ2,1..j) at the tested j under white noise σ.

    Var(Δψ2,j) = σ²(1 − 1/j): the sample's own σ² less what the mean shares
    with it (the mean's σ²/j). The tests are independent: Cov(Δψ2,j, Δψ2,k)
    = −σ²/k + σ²/k = 0 for j < k (ψ2,j is in both means, with weight 1/k in
    the later one), and jointly Gaussian.
    """
    return [sigma_deg * math.sqrt(1.0 - 1.0 / j) for j in range(max(1, min_samples), samples + 1)]
