"""Online, robust baseline and noise estimates of one sensor channel.

A change detector needs three things about the pre-junction signal: its level
(the baseline the change is measured from), its noise level σ, and how
correlated the noise is (lag-1 coefficient ρ), because a sum of correlated
samples is noisier than the same sum of white ones. All three are estimated
here from the samples themselves, so a detector needs no noise figure from
the mission author:

* the baseline is an exponentially weighted mean of the samples *lagged* by a
  guard of a few samples (so the samples being tested are never part of their
  own reference), started on the median of the first nine and then updated
  with each step clipped at a few σ (a spike moves it little); until
  ``baseline_samples`` have been seen it weighs every sample alike, like
  eq. (18)'s mean;
* σ is the RMS of the residuals x − baseline over the last
  ``window_samples`` lagged samples, each winsorised at 2.5 times the
  median-absolute-deviation σ (1.4826·median|r|) and corrected for the
  winsorising: a spike adds no more than an ordinary 2.5σ sample, and the
  estimate is nearly as efficient as a plain RMS (the MAD alone needs about
  2.7 times the samples for the same accuracy);
* ρ is the lag-1 autocorrelation of the same winsorised residuals, corrected
  for its small-sample bias ((1 + 4ρ)/n), shrunk by half a standard error
  (0.5/√n) and clipped to [0, 0.95], so white noise mostly reads 0 and
  correlated noise widens the test instead of fooling it;
* σ_d = 1.4826·median|Δx| / √2 from the first differences (what a slow drift
  does not move) is kept for reference: for AR(1) noise it reads σ·sqrt(1 − ρ),
  too low, which is why it is not the σ used.

Estimates are refreshed every ``update_every`` samples from preallocated ring
buffers (one in-place sort of ``window_samples`` floats), so a tick costs a
few float operations.
"""

from __future__ import annotations

import math

__all__ = ["ChannelNoise", "MAD_TO_SIGMA", "RHO_MAX", "student_threshold"]

MAD_TO_SIGMA = 1.4826
"""σ of a Gaussian per unit of median absolute deviation."""

RHO_MAX = 0.95
"""Largest lag-1 correlation used (beyond it the normalisation explodes)."""
WINSOR_SIGMA = 2.5
"""Residuals are winsorised at this many MAD-σ before the variance is taken."""
WINSOR_VAR_FACTOR = 0.97756
"""E[min(Z², 2.5²)] for a standard normal Z: the winsorised variance's bias."""


_ROBUST_START = 9
"""Samples whose median starts the baseline (then the clipped EWMA takes over)."""
WINSOR_EFFICIENCY = 0.9
"""Degrees of freedom of the winsorised variance per residual (vs a plain RMS of Gaussian noise)."""


def student_threshold(z: float, dof: float) -> float:
    """The Student-t quantile matching the normal quantile ``z`` at ``dof`` degrees of freedom.

    A statistic standardised by an *estimated* σ has heavier tails than a
    normal one (Student's t); without this, the first seconds of an approach,
    with σ from a handful of samples, trigger far more often than the
    threshold promises. Cornish-Fisher expansion to 1/ν² (within 1.5% of the
    exact quantile for ν ≥ 18 at z ≤ 5), no SciPy needed.
    """
    if dof <= 0.0:
        return math.inf
    z3 = z * z * z
    z5 = z3 * z * z
    return z + (z3 + z) / (4.0 * dof) + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * dof * dof)


class ChannelNoise:
    """Baseline, σ and lag-1 correlation of one channel, updated one sample at a time."""

    __slots__ = (
        "baseline_samples", "guard_samples", "window_samples", "update_every", "sigma_floor",
        "clip_sigma", "count", "baseline", "sigma", "sigma_diff", "rho",
        "_delay", "_resid", "_diff", "_scratch", "_start", "_n_base", "_prev", "_n_resid", "_n_diff",
    )

    def __init__(
        self,
        *,
        baseline_samples: int = 40,
        guard_samples: int = 4,
        window_samples: int = 100,
        update_every: int = 5,
        sigma_floor: float = 0.02,
        clip_sigma: float = 3.0,
    ) -> None:
        self.baseline_samples = max(1, int(baseline_samples))
        self.guard_samples = max(0, int(guard_samples))
        self.window_samples = max(4, int(window_samples))
        self.update_every = max(1, int(update_every))
        self.sigma_floor = float(sigma_floor)
        self.clip_sigma = float(clip_sigma)
        self._delay = [0.0] * max(1, self.guard_samples)
        self._resid = [0.0] * self.window_samples
        self._diff = [0.0] * self.window_samples
        self._scratch = [0.0] * self.window_samples
        self._start = [0.0] * _ROBUST_START
        self.reset()

    def reset(self) -> None:
        self.count = 0
        self.baseline = math.nan
        self.sigma = self.sigma_floor
        self.sigma_diff = self.sigma_floor
        self.rho = 0.0
        self._n_base = 0
        self._prev = math.nan
        self._n_resid = 0
        self._n_diff = 0

    def push(self, x: float) -> float:
        """Feed one sample; returns its residual against the (lagged) baseline."""
        n = self.count
        self.count = n + 1
        if n == 0:
            self.baseline = x
        else:
            self._diff[self._n_diff % self.window_samples] = x - self._prev
            self._n_diff += 1
        self._prev = x
        residual = x - self.baseline
        # the sample leaving the guard delay updates the baseline
        g = self.guard_samples
        if g == 0:
            self._absorb(x)
        else:
            slot = n % g  # holds x_{n-g}, the sample leaving the delay now
            if n >= g:
                self._absorb(self._delay[slot])
            self._delay[slot] = x
        if self.count % self.update_every == 0:
            self._estimate()
        return residual

    def _absorb(self, x_old: float) -> None:
        self._n_base += 1
        r = x_old - self.baseline
        self._resid[self._n_resid % self.window_samples] = r
        self._n_resid += 1
        if self._n_base <= _ROBUST_START:
            self._start[self._n_base - 1] = x_old
            if self._n_base == _ROBUST_START:
                self._restart()
                return
            # the plain running mean until a median of the first samples exists
            self.baseline += r / self._n_base
            return
        limit = self.clip_sigma * self.sigma
        r = max(-limit, min(limit, r))
        alpha = max(1.0 / self._n_base, 1.0 / self.baseline_samples)
        self.baseline += alpha * r

    def _restart(self) -> None:
        """Re-centre on the median of the first samples (a spike among them must not set the level)."""
        st = self._start
        st.sort()
        k = len(st)
        median = st[k // 2] if k % 2 else 0.5 * (st[k // 2 - 1] + st[k // 2])
        shift = median - self.baseline
        for i in range(min(self._n_resid, self.window_samples)):
            self._resid[i] -= shift
        self.baseline = median
        self._estimate()

    def _median_abs(self, ring: list[float], n: int) -> float:
        k = min(n, self.window_samples)
        s = self._scratch
        for i in range(k):
            s[i] = abs(ring[i])
        for i in range(k, self.window_samples):
            s[i] = math.inf
        s.sort()
        return s[k // 2] if k % 2 else 0.5 * (s[k // 2 - 1] + s[k // 2])

    def _estimate(self) -> None:
        n = self._n_resid
        if n < 6:
            return
        w = self.window_samples
        k = min(n, w)
        mad = max(MAD_TO_SIGMA * self._median_abs(self._resid, n), self.sigma_floor)
        # winsorised variance: as robust as the MAD to spikes, far less noisy
        cap = WINSOR_SIGMA * mad
        ring = self._resid
        first = (n - k) % w  # oldest entry, then chronological order
        sq = 0.0
        lag = 0.0
        prev = 0.0
        for i in range(k):
            r = ring[(first + i) % w]
            r = cap if r > cap else (-cap if r < -cap else r)
            sq += r * r
            if i:
                lag += r * prev
            prev = r
        sigma = max(math.sqrt(sq / (k * WINSOR_VAR_FACTOR)), self.sigma_floor)
        if self._n_diff >= 6:
            self.sigma_diff = max(
                MAD_TO_SIGMA * self._median_abs(self._diff, self._n_diff) / math.sqrt(2.0), self.sigma_floor
            )
        self.sigma = sigma
        # lag-1 correlation: the sample estimate is biased low by about (1 + 4ρ)/n;
        # shrunk by half a standard error so that white noise mostly reads ρ = 0
        rho = lag / sq if sq > 0.0 else 0.0
        rho += (1.0 + 4.0 * max(rho, 0.0)) / k
        self.rho = min(RHO_MAX, max(0.0, rho - 0.5 / math.sqrt(k)))

    @property
    def dof(self) -> float:
        """Effective degrees of freedom of the σ estimate (0 before the first estimate)."""
        if self._n_resid < 6:
            return 0.0
        n = WINSOR_EFFICIENCY * min(self._n_resid, self.window_samples)
        return n * (1.0 - self.rho) / (1.0 + self.rho)  # correlated samples count less

    @property
    def baseline_variance_factor(self) -> float:
        """Variance of the baseline in units of σ² (white noise), for the test's normalisation."""
        if self._n_base == 0:
            return 1.0
        alpha = max(1.0 / self._n_base, 1.0 / self.baseline_samples)
        return alpha if alpha >= 1.0 / self._n_base else alpha / (2.0 - alpha)
