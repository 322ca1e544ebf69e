"""Head spring stiffness K and natural angle Θnat from recorded contact-loss transients.

When the head sphere leaves the wall at a tee, link 4 swings on its spring
and the middle joint angle steps up (ψ2 rises ~1.5-2.7° within ~0.2 s). The
simulator's own chain gives that step for any K and Θnat
(:func:`airo_mission.backends.sim.step_model.build_step_curve`: eqs 9-11,
rubber, eq. 12, with the tee's gravity and the sphere rolling off the edge), so calibration fits *that*
model to the recorded ψ2 with :func:`scipy.optimize.least_squares`: per
transient a baseline and the contact-loss time (between ticks), shared
spring parameters. Only transients recorded under torque control for at
least 0.5 s after the jump are used: at a T-branch detection the engine
switches to angle control one tick later and the rest of the step is gone.

What the step identifies: K and Θnat act almost only through the spring's
torque at contact loss, K·(Θnat − θ4(0)); their separate effects on the
shape of a step sampled at 50 ms are below the noise (docs/calibration.md
has the numbers). So K is fitted with Θnat held at the base robot's value
unless asked otherwise, the two-parameter fit is reported with its
correlation, and the spring torque is reported as what the runs identify.
Uncertainties come from the fit's Jacobian (covariance (JᵀJ)⁻¹·s²).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from airo_mission.backends.sim.course_geometry import TeeConditions, tee_conditions
from airo_mission.backends.sim.step_model import build_step_curve
from airo_mission.calibration.noise import Estimate, jump_indices
from airo_mission.calibration.runs import RunRecord, tee_chainages_m
from airo_mission.robot.geometry import straight_posture
from airo_mission.robot.params import RobotParams, apply_overrides

__all__ = ["Transient", "SpringFit", "find_transients", "fit_spring"]

BEFORE_S = 1.0
AFTER_MAX_S = 3.0
AFTER_MIN_S = 0.5
TEE_NEAR_M = 0.1
RISE_DEG = 0.8


@dataclass(frozen=True)
class Transient:
    """One usable contact-loss step: its window of ticks and the tee's conditions."""

    run: str
    t_s: NDArray[np.float64]
    psi2_deg: NDArray[np.float64]
    jump_t_s: float
    odometry_m: float
    tee_index: int
    cond: TeeConditions
    torque_nm: float
    speed_mps: float
    pipe_diameter_m: float


@dataclass
class SpringFit:
    stiffness: Estimate
    natural_angle: Estimate | None
    spring_torque_nm: Estimate
    both_free_correlation: float | None
    both_free: dict[str, Estimate] = field(default_factory=dict)
    residual_sigma_deg: float = math.nan
    transients: int = 0
    contact_loss_odometry_m: list[tuple[str, float, float]] = field(default_factory=list)
    """(run, odometry at the fitted contact-loss time, the tee's chainage) per transient."""


def find_transients(run: RunRecord, robot: RobotParams) -> list[Transient]:
    """The contact-loss steps of one run that a fit can use (see the module docstring)."""
    loaded = run.loaded
    if loaded is None or loaded.pipe is None:
        return []
    c = run.columns
    t, psi2 = c["t_s"], c["psi2_deg"]
    tees = tee_chainages_m(loaded.pipe)
    if not tees:
        return []
    period = float(np.median(np.diff(t)))
    before, after_max, after_min = (round(s / period) for s in (BEFORE_S, AFTER_MAX_S, AFTER_MIN_S))
    out: list[Transient] = []
    dp = loaded.pipe.inner_diameter_m
    jumps = jump_indices(np.nan_to_num(psi2))
    for n, j in enumerate(jumps):
        lo = max(0, j - before)
        rise = float(np.median(psi2[j:j + 10]) - np.median(psi2[max(0, j - 10):j]))
        odo = float(c["odometry_m"][j])
        idx, chain, tee = min(tees, key=lambda x: abs(x[1] - odo))
        if rise < RISE_DEG or abs(chain - odo) > TEE_NEAR_M:
            continue  # a drop (contact restored), a torque step, or away from any tee
        cond = tee_conditions(tee, robot, dp)
        full = build_step_curve(cond, robot, float(c["tau3d_nm"][j]), pipe_diameter_m=dp)
        expected = full.at(full.release_s + 0.5) * robot.pot2_gear_ratio  # 0.5 s after the sphere left the edge
        if rise < 0.5 * expected:
            continue  # too small for this tee's contact loss: noise, or a second jump on a raised level
        stop = min(len(run), j + after_max, jumps[n + 1] - 6 if n + 1 < len(jumps) else len(run))
        same = (run.mode[lo:stop] == "TORQUE") & (np.abs(c["tau3d_nm"][lo:stop] - c["tau3d_nm"][j]) < 1e-9)
        bad = np.where(~same)[0]
        if bad.size:
            if lo + int(bad[0]) < j:
                continue
            stop = lo + int(bad[0])
        if stop - j < after_min:
            continue
        speed = float(np.median(np.abs(c["speed_mps"][max(0, j - 4):j + 1])))
        sl = slice(lo, stop)
        out.append(Transient(str(run.path), t[sl].copy(), psi2[sl].copy(), float(t[j]), odo, idx,
                             cond, float(c["tau3d_nm"][j]), speed, dp))
    return out


def _curve_fn(robot: RobotParams, tr: list[Transient]):  # type: ignore[no-untyped-def]
    @lru_cache(maxsize=64)
    def curve(k: float, nat: float, i: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        r = apply_overrides(robot, {"spring_stiffness_nm_per_deg": k, "spring_natural_angle_deg": nat})
        x = tr[i]
        sc = build_step_curve(x.cond, r, x.torque_nm, x.speed_mps, pipe_diameter_m=x.pipe_diameter_m)
        # time from the sphere leaving the edge (the jump the data shows), not from its centre reaching it
        grid = np.arange(sc.theta3_change_deg.shape[0], dtype=float) * sc.dt_s - _release_s(x)
        return grid, sc.theta3_change_deg * r.pot2_gear_ratio

    return curve


def _release_s(x: Transient) -> float:
    """How long after the head's centre reached the edge the sphere left it (Rr/v, sim/edge_release.py)."""
    return x.cond.release_travel_m / x.speed_mps if x.speed_mps > 0 else 0.0


def _fit(robot: RobotParams, tr: list[Transient], free_nat: bool) -> tuple[NDArray[np.float64], NDArray[np.float64], float, int]:
    k0, nat0 = robot.spring_stiffness_nm_per_deg, robot.spring_natural_angle_deg
    curve = _curve_fn(robot, tr)
    ns = 2 if free_nat else 1

    def unpack(p: NDArray[np.float64]) -> tuple[float, float]:
        k = k0 * math.exp(float(p[0]))
        nat = nat0 + (float(p[1]) if free_nat else 0.0)
        return k, nat

    def residuals(p: NDArray[np.float64]) -> NDArray[np.float64]:
        k, nat = unpack(p)
        out = []
        for i, x in enumerate(tr):
            base, t0 = p[ns + 2 * i], p[ns + 2 * i + 1]
            grid, step = curve(round(k, 12), round(nat, 9), i)
            out.append(x.psi2_deg - (base + np.interp(x.t_s - t0, grid, step, left=0.0)))
        return np.concatenate(out)

    p0 = [0.0] + ([0.0] if free_nat else [])
    lb = [-1.5] + ([-40.0] if free_nat else [])
    ub = [1.5] + ([40.0] if free_nat else [])
    for x in tr:
        pre = x.t_s < x.jump_t_s - 0.05
        p0 += [float(np.mean(x.psi2_deg[pre])) if pre.any() else float(x.psi2_deg[0]), x.jump_t_s - 0.025]
        lb += [-180.0, x.jump_t_s - 0.15]
        ub += [180.0, x.jump_t_s + 0.01]
    res = least_squares(residuals, np.asarray(p0), bounds=(lb, ub), x_scale="jac", method="trf")
    m, npar = res.fun.shape[0], res.x.shape[0]
    s2 = float(np.dot(res.fun, res.fun)) / max(m - npar, 1)
    cov = np.linalg.pinv(res.jac.T @ res.jac) * s2
    return res.x, cov, math.sqrt(s2), ns


def _est(value: float, std: float) -> Estimate:
    return Estimate(value, std, value - 1.96 * std, value + 1.96 * std)


def fit_spring(runs: list[RunRecord], robot: RobotParams) -> tuple[SpringFit | None, int]:
    """The spring fit over every usable transient of ``runs`` (None without one) and how many were found."""
    tr = [x for run in runs for x in find_transients(run, robot)]
    if not tr:
        return None, 0
    k0, nat0 = robot.spring_stiffness_nm_per_deg, robot.spring_natural_angle_deg
    theta4 = straight_posture(robot, tr[0].torque_nm, tr[0].pipe_diameter_m).theta4_deg
    x, cov, s, _ = _fit(robot, tr, free_nat=False)
    k = k0 * math.exp(float(x[0]))
    k_sd = k * math.sqrt(max(float(cov[0, 0]), 0.0))
    fit = SpringFit(
        stiffness=_est(k, k_sd),
        natural_angle=None,
        spring_torque_nm=_est(k * (nat0 - theta4), k_sd * (nat0 - theta4)),
        both_free_correlation=None,
        residual_sigma_deg=s,
        transients=len(tr),
    )
    for i, t in enumerate(tr):
        t0 = float(x[1 + 2 * i + 1]) - _release_s(t)  # the head's centre at the edge
        fit.contact_loss_odometry_m.append((t.run, t0, t.odometry_m))
    if len(tr) >= 2:
        x2, cov2, _, _ = _fit(robot, tr, free_nat=True)
        k2 = k0 * math.exp(float(x2[0]))
        nat2 = nat0 + float(x2[1])
        sd_u, sd_n = math.sqrt(max(float(cov2[0, 0]), 0.0)), math.sqrt(max(float(cov2[1, 1]), 0.0))
        corr = float(cov2[0, 1]) / (sd_u * sd_n) if sd_u > 0 and sd_n > 0 else 1.0
        fit.both_free = {"spring_stiffness_nm_per_deg": _est(k2, k2 * sd_u),
                         "spring_natural_angle_deg": _est(nat2, sd_n)}
        fit.both_free_correlation = corr
        if abs(corr) < 0.95 and sd_n < 0.05 * abs(nat2 - theta4) and k2 * sd_u < 0.05 * k2:
            fit.stiffness = fit.both_free["spring_stiffness_nm_per_deg"]
            fit.natural_angle = fit.both_free["spring_natural_angle_deg"]
    return fit, len(tr)
