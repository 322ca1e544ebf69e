"""Potentiometer noise from straight-pipe stretches under torque control: σ per pot, AR(1), cross-correlation.

In a straight pipe at a steady torque and speed the true ψ1 and ψ2 are
constant (the firmware acts on noise-free values, docs/simulator.md), so
what a smooth fit leaves is the potentiometers' noise. A stretch is a run of
ticks with the same state, TORQUE mode and the same τ3d and speed; its
first 0.5 s (the torque loop settling) is dropped, and so is every second
within 1 s of a jump in ψ2 (a contact loss or its restoration: not noise).
Each stretch gets a quadratic in time (ordinary least squares; slow drift
and odometry-dependent posture stay in the fit, not in σ).

Uncertainties: σ from the χ² distribution of the pooled residual sum of
squares with the degrees of freedom cut to the effective number of samples
of an AR(1) series, n·(1 − ρ²)/(1 + ρ²); correlations from Fisher's z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import stats

from airo_mission.calibration.runs import RunRecord

__all__ = ["NoiseEstimate", "Estimate", "estimate_noise", "jump_indices", "stretches"]

SETTLE_S = 0.5
JUMP_GUARD_S = 1.0
JUMP_DEG = 0.8
MIN_STRETCH = 20
POLY_DEGREE = 2


@dataclass(frozen=True)
class Estimate:
    """A value with its standard error and 95% interval."""

    value: float
    std: float
    low: float
    high: float

    def as_dict(self) -> dict[str, Any]:
        return {"value": self.value, "std": self.std, "ci95": [self.low, self.high]}


@dataclass(frozen=True)
class NoiseEstimate:
    psi1_sigma_deg: Estimate
    psi2_sigma_deg: Estimate
    psi1_ar1: Estimate
    psi2_ar1: Estimate
    cross_correlation: Estimate
    samples: int
    stretches: int


def jump_indices(psi2_deg: NDArray[np.float64], half_window: int = 6, jump_deg: float = JUMP_DEG) -> list[int]:
    """Ticks where ψ2's median steps by more than ``jump_deg`` (contact loss, restoration), one per jump."""
    n = psi2_deg.shape[0]
    out: list[int] = []
    k = half_window
    while k < n - half_window:
        before = float(np.median(psi2_deg[k - half_window:k]))
        after = float(np.median(psi2_deg[k:k + half_window]))
        if abs(after - before) > jump_deg:
            # the tick of the largest single change near here
            lo, hi = max(1, k - half_window), min(n, k + half_window)
            j = lo + int(np.argmax(np.abs(np.diff(psi2_deg[lo - 1:hi]))))
            out.append(j)
            k = j + 2 * half_window
        else:
            k += 1
    return out


def stretches(run: RunRecord) -> list[NDArray[np.intp]]:
    """Index arrays of the steady torque-control stretches of one run (see the module docstring)."""
    c = run.columns
    t = c["t_s"]
    period = float(np.median(np.diff(t))) if len(run) > 1 else 0.05
    keep = (run.mode == "TORQUE") & np.isfinite(c["psi1_deg"]) & np.isfinite(c["psi2_deg"])
    key = list(zip(run.state, run.mode, np.round(c["tau3d_nm"], 6), np.sign(c["speed_mps"]), strict=True))
    changes = t[[i for i in range(1, len(run)) if key[i] != key[i - 1]]]
    for j in jump_indices(np.nan_to_num(c["psi2_deg"])):
        if changes.size and np.min(np.abs(changes - t[j])) <= 2.5 * period:
            continue  # a commanded torque step: the settle time after the change drops it
        keep &= np.abs(t - t[j]) > JUMP_GUARD_S
    out: list[NDArray[np.intp]] = []
    start = 0
    for i in range(1, len(run) + 1):
        if i == len(run) or key[i] != key[start] or t[i] - t[i - 1] > 1.5 * period:
            idx = np.arange(start, i)
            idx = idx[(t[idx] >= t[start] + SETTLE_S) & keep[idx]]
            # split where the jump guard cut a hole
            for piece in np.split(idx, np.where(np.diff(idx) > 1)[0] + 1):
                if piece.shape[0] >= MIN_STRETCH:
                    out.append(piece)
            start = i
    return out


def _residuals(t: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    x = t - t.mean()
    design = np.vander(x, POLY_DEGREE + 1)
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    return np.asarray(y - design @ coef, dtype=float)


def _lag1(pieces: list[NDArray[np.float64]]) -> tuple[float, int]:
    num = sum(float(np.dot(r[1:], r[:-1])) for r in pieces)
    den = sum(float(np.dot(r, r)) for r in pieces)
    n = sum(r.shape[0] - 1 for r in pieces)
    return (num / den if den > 0 else 0.0), n


def _correlation(rho: float, n: int) -> Estimate:
    rho = max(-0.999999, min(0.999999, rho))
    se = 1.0 / math.sqrt(max(n - 3, 1))
    z = math.atanh(rho)
    return Estimate(rho, (1 - rho * rho) * se, math.tanh(z - 1.96 * se), math.tanh(z + 1.96 * se))


def _sigma(pieces: list[NDArray[np.float64]], ar1: float) -> Estimate:
    ssr = sum(float(np.dot(r, r)) for r in pieces)
    dof = sum(r.shape[0] - (POLY_DEGREE + 1) for r in pieces)
    sigma = math.sqrt(ssr / dof)
    a2 = min(ar1 * ar1, 0.99)
    eff = max(dof * (1 - a2) / (1 + a2), 2.0)
    low = sigma * math.sqrt(eff / stats.chi2.ppf(0.975, eff))
    high = sigma * math.sqrt(eff / stats.chi2.ppf(0.025, eff))
    return Estimate(sigma, sigma / math.sqrt(2 * eff), low, high)


def estimate_noise(runs: list[RunRecord]) -> NoiseEstimate | None:
    """Noise of both potentiometers pooled over every steady stretch of every run (None without one)."""
    r1: list[NDArray[np.float64]] = []
    r2: list[NDArray[np.float64]] = []
    for run in runs:
        c = run.columns
        for idx in stretches(run):
            r1.append(_residuals(c["t_s"][idx], c["psi1_deg"][idx]))
            r2.append(_residuals(c["t_s"][idx], c["psi2_deg"][idx]))
    if not r1:
        return None
    a1, n1 = _lag1(r1)
    a2, n2 = _lag1(r2)
    x, y = np.concatenate(r1), np.concatenate(r2)
    cross = float(np.corrcoef(x, y)[0, 1])
    return NoiseEstimate(
        psi1_sigma_deg=_sigma(r1, a1),
        psi2_sigma_deg=_sigma(r2, a2),
        psi1_ar1=_correlation(a1, n1),
        psi2_ar1=_correlation(a2, n2),
        cross_correlation=_correlation(cross, int(x.shape[0])),
        samples=int(x.shape[0]),
        stretches=len(r1),
    )
