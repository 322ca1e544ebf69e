"""A detector that fuses both potentiometers of the SEA and checks the torque.

Physics (docs/detection.md): at contact loss the pipe lets θ3 rise by Δθ3
(eq. 12). Potentiometer 2 sees R2·Δθ3. The torque loop (eqs 15-16) keeps the
spring's twist at τ3d/Ke, so the motor side follows and potentiometer 1 sees
about R1·Δθ3 a few tens of milliseconds later — a second, independent
measurement of the same motion (its noise is its own). The torque
τ3 = Ke·(ψ1/R1 − ψ2/R2) (eqs 3-4) is a linear combination of the two, so it
carries no third piece of evidence about θ3; what it does tell is whether the
two potentiometers *agree*: during a real contact loss τ3 moves by only a few
hundredths of a Nm (the loop holds it), while a spike on one potentiometer
shows as a torque jump of Ke·spike/R.

So, per sample:

1. residuals r1, r2 of ψ1 and ψ2 against their lagged baselines, with σ1, σ2
   estimated online (:class:`.robust.ChannelNoise`);
2. the inverse-variance estimate of the ψ2 change from both,
   u = (a·r1/σ1² + r2/σ2²) / (a²/σ1² + 1/σ2²), where a = ``psi1_ratio`` is the
   expected ψ1 change per degree of ψ2 change (R1/R2 = 0.64 on AIRo-5.2);
3. the torque check: the disagreement of the two estimates, r2 − r1/a, is
   the SEA torque residual −(R2/Ke)·Δτ3 (for a = R1/R2; computed from the
   pots so that no robot constant is needed). Neither pot's estimate may run
   ahead of the other's by more than ``agreement_sigma`` times that
   residual's noise: when one does (a spike on one potentiometer, a torque
   jump the loop would never allow), that sample keeps only the smaller
   estimate, shrunk to the noise level of a fused sample, while a real
   contact loss, where ψ1 follows ψ2 within a few hundredths of a Nm,
   passes unchanged;
4. a matched filter for the rising transient (the n3 drop of eqs 9-11 takes
   about 0.2 s, slower with no wall in front): over the last m ≤
   ``window_samples`` samples, S_m = Σ_j j·u_j with ramp weights — on
   AR(1)-whitened data (u_k − ρ_u·u_{k−1} against the whitened ramp) when
   the noise is correlated — normalised by its own standard deviation under
   the estimated σ_u and lag-1 correlation ρ_u of u; the statistic is
   max_m S_m / sd(S_m), in σ units, and it triggers
   above ``threshold_sigma`` — widened to the Student-t quantile of the same
   tail probability for the degrees of freedom of the σ estimate
   (:func:`.robust.student_threshold`) — from the ``min_samples``-th sample
   on. The widening alone does not cover the first tested samples: with
   testing from the 20th sample the statistic crossed 3σ ten times as often
   in the first dozen tested samples as later (the baselines then rest on a
   dozen samples); from the 40th the rates agree (docs/detection.md).

The ramp weights are what a change whose size grows over the window calls
for (the matched filter of a linear rise); a step that is already full after
one sample still drives the m = 1 term.
"""

from __future__ import annotations

import math
from typing import ClassVar

from pydantic import BaseModel, Field

from airo_mission.detection.base import Detection, Detector, DetectorParams, DetectorSample
from airo_mission.detection.budget import union_threshold_sigma
from airo_mission.detection.robust import ChannelNoise, student_threshold

__all__ = ["SeaTorqueDetector", "SeaTorqueParams"]


class SeaTorqueParams(DetectorParams):
    threshold_sigma: float = Field(3.85, gt=0, le=100, description="trigger when the matched statistic exceeds this [σ]")
    window_samples: int = Field(4, ge=1, le=20, description="longest transient the matched filter spans [samples]")
    psi1_ratio: float = Field(0.64, ge=0, le=10, description="expected Δψ1 per Δψ2 at contact loss (R1/R2); 0 = ψ2 only")
    agreement_sigma: float = Field(2.0, gt=0, le=100, description="how far one pot may run ahead of the other [σ of the τ3 residual]")
    clip_sigma: float = Field(6.0, gt=0, le=100, description="cap on one fused sample's residual [σ]")
    min_samples: int = Field(40, ge=8, le=10_000, description="warm-up: samples before the test starts")
    baseline_samples: int = Field(30, ge=1, le=100_000, description="time constant of the baseline means [samples]")
    noise_window_samples: int = Field(200, ge=8, le=1000, description="samples in each noise estimate")
    sigma_floor_deg: float = Field(0.02, gt=0, le=10, description="lower bound on the estimated σ of ψ1 and ψ2")


class SeaTorqueDetector(Detector):
    """ψ1 + ψ2 fused by inverse variance, checked against the τ3 residual, matched to a rising transient."""

    Params: ClassVar[type[SeaTorqueParams]] = SeaTorqueParams
    name: ClassVar[str] = "sea_torque"

    @classmethod
    def threshold_for_budget(cls, params: BaseModel, budget: float, samples: int, sigma_deg: float) -> BaseModel:
        """``threshold_sigma`` from the budget by the union bound over every matched filter it tests.

        From the ``min_samples``-th sample on, each sample tests m = 1..``window_samples``
        overlapping filters (max_m S_m/sd(S_m), each N(0, 1) under the noise), so
        tests = (samples − min_samples + 1)·window_samples and z = Q⁻¹(budget/tests):
        conservative, as overlapping filters cross together; the Student-t widening
        for the estimated σ is applied on top by the detector. σ itself is not
        needed: the statistic is in σ units.
        """
        p = SeaTorqueParams.model_validate(params.model_dump())
        tests = max(1, samples - p.min_samples + 1) * p.window_samples
        return p.model_copy(update={"threshold_sigma": union_threshold_sigma(budget, tests)})

    def __init__(self, params: SeaTorqueParams) -> None:
        super().__init__(params)
        p = params
        self._h = float(p.threshold_sigma)
        self._L = int(p.window_samples)
        self._a = float(p.psi1_ratio)
        self._gate = float(p.agreement_sigma)
        self._c = float(p.clip_sigma)
        self._min = int(p.min_samples)
        guard = self._L  # the tested window never feeds its own baseline
        common = dict(baseline_samples=p.baseline_samples, guard_samples=guard, window_samples=p.noise_window_samples)
        self._n1 = ChannelNoise(sigma_floor=p.sigma_floor_deg, **common)
        self._n2 = ChannelNoise(sigma_floor=p.sigma_floor_deg, **common)
        # u has no level of its own (residuals are already centred): a long,
        # unlagged baseline only tracks a possible bias; σ_u and ρ_u are what matter
        self._nu = ChannelNoise(
            baseline_samples=10 * p.baseline_samples, guard_samples=guard, window_samples=p.noise_window_samples,
            sigma_floor=p.sigma_floor_deg / 4.0,
        )
        self._u = [0.0] * (self._L + 1)
        self._eps = [0.0] * self._L
        self._tw = [float(j) for j in range(1, self._L + 1)]  # whitened ramp template
        self._sd = [1.0] * self._L  # sd(S_m) / σ_u for m = 1..L at the current ρ_u
        self._sd_key: tuple[float, float] = (math.nan, math.nan)
        self.delta_psi2_deg = math.nan  # ψ2 against its lagged baseline; the statistic is the matched filter in σ

    def reset(self) -> None:
        for n in (self._n1, self._n2, self._nu):
            n.reset()
        for i in range(self._L + 1):
            self._u[i] = 0.0
        self.statistic = math.nan
        self.delta_psi2_deg = math.nan

    def _refresh_sd(self, rho: float, vb: float) -> None:
        """Whitened ramp template and sd(S_m)/σ_u for m = 1..L at lag-1 correlation ρ.

        With AR(1) noise e_k = ρ·e_{k−1} + ε_k, the innovations ε_k = e_k − ρ·e_{k−1}
        are white with variance σ²(1 − ρ²); the matched filter of the ramp s_j = j
        (s_0 = 0, the sample before the window) on whitened data uses
        s'_j = s_j − ρ·s_{j−1}, and Var(Σ s'_j·ε_j) = σ²(1 − ρ²)·Σ s'_j². A baseline
        error b (variance vb·σ²·(1 + ρ)/(1 − ρ)) enters every ε as b(1 − ρ):
        + σ²(1 − ρ²)·vb·(Σ s'_j)². For ρ = 0 this is the plain ramp filter.
        """
        key = (rho, vb)
        if key == self._sd_key:
            return
        self._sd_key = key
        tw = self._tw
        for j in range(1, self._L + 1):
            tw[j - 1] = j - rho * (j - 1)
        scale = 1.0 - rho * rho
        for m in range(1, self._L + 1):
            sq = sum(t * t for t in tw[:m])
            tot = sum(tw[:m])
            self._sd[m - 1] = math.sqrt(scale * (sq + vb * tot * tot))

    def _fuse(self, r1: float, r2: float) -> float:
        """Inverse-variance ψ2-equivalent change from both pots, each capped by what the other supports."""
        a = self._a
        if a <= 0.0 or not math.isfinite(r1):
            return r2
        e1 = r1 / a  # ψ1's estimate of the ψ2 change
        s1 = self._n1.sigma / a
        s2 = self._n2.sigma
        # e2 − e1 is −(R2/Ke)·Δτ3 when a = R1/R2: the SEA's torque residual. The torque
        # loop holds τ3 through a real contact loss, so neither pot may run ahead of
        # the other by more than agreement_sigma of that residual's noise (a spike on
        # one potentiometer is a torque jump).
        margin = self._gate * math.sqrt(s1 * s1 + s2 * s2)
        w1 = 1.0 / (s1 * s1)
        w2 = 1.0 / (s2 * s2)
        fused_sd = 1.0 / math.sqrt(w1 + w2)
        if abs(r2 - e1) > margin:
            # one pot is an outlier: keep the smaller estimate alone, shrunk so its
            # noise is that of a fused sample (it then adds evidence at the same
            # false-alarm rate as any other sample)
            return e1 * fused_sd / s1 if r2 > e1 else r2 * fused_sd / s2
        return (w1 * e1 + w2 * r2) / (w1 + w2)

    def update(self, sample: DetectorSample) -> Detection | None:
        p1, p2 = sample.psi1_deg, sample.psi2_deg
        if not math.isfinite(p2):
            return None
        r2 = self._n2.push(p2)
        self.delta_psi2_deg = r2
        r1 = self._n1.push(p1) if math.isfinite(p1) else math.nan
        u = self._fuse(r1, r2)
        n = self._n2.count
        L = self._L
        if n > 2 * L:  # before that the channel baselines rest on the first sample alone
            self._nu.push(u)
        size = L + 1  # the window and the sample before it
        buf = self._u
        buf[n % size] = u
        if n < self._min:
            self.statistic = math.nan
            return None
        nu = self._nu
        rho = round(nu.rho, 2)
        self._refresh_sd(rho, round(self._n2.baseline_variance_factor, 3))
        sigma_u = nu.sigma
        cap = self._c * sigma_u
        tw = self._tw
        best = -math.inf
        # S_m over the last m samples, whitened, the newest weighted most
        prev = buf[(n - L) % size]
        prev = prev if prev < cap else cap
        eps = self._eps
        for j in range(L):  # innovations of the last L samples, oldest first
            x = buf[(n - L + 1 + j) % size]
            x = x if x < cap else cap
            eps[j] = x - rho * prev
            prev = x
        for m in range(1, min(L, n - 1) + 1):
            acc = 0.0
            for j in range(m):
                acc += tw[j] * eps[L - m + j]
            stat = acc / (sigma_u * self._sd[m - 1])
            if stat > best:
                best = stat
        self.statistic = best
        if best > student_threshold(self._h, nu.dof):
            return Detection(sample.t_s, sample.odometry_m, r2, best, self.name)
        return None
