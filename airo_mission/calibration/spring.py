"""Head spring stiffness K and natural angle Θnat from recorded contact-loss transients.

When the head sphere leaves the wall at a tee, link 4 swings on its spring
and the middle joint angle steps up (ψ2 rises ~1.5-2.7° within ~0.2 s). The
simulator's own chain gives that step for any K and Θnat
(:func:`airo_mission.backends.sim.step_model.build_step_curve`: eqs 9-11,
rubber, eq. 12, with the tee's gravity and the sphere rolling off the edge), so calibration fits *that*
model to the recorded ψ2 by least squares: per transient a baseline and
the contact-loss time (between ticks, fitted globally for every spring:
:func:`_concentrated`), shared spring parameters
(:func:`scipy.optimize.minimize`, Nelder-Mead, or ``minimize_scalar`` for K
alone). Only transients recorded under torque control for at
least 0.5 s after the jump are used: at a T-branch detection the engine
switches to angle control one tick later and the rest of the step is gone.

What a step identifies: at a tee whose bending plane is horizontal (course
A) K and Θnat act almost only through the spring's torque at contact loss,
K·(Θnat − θ4(0)); their separate effects on the shape of a step sampled at
50 ms are below the noise (correlation ≈ −0.99 fitted both free). At a tee
whose bending plane is vertical (course C: horizontal branch into a
vertical main) the head's weight puts a known torque on the spring (eq. 9's
M4·g·Lg4·sin(φ4 + γ)); the spring settles Gravity/K away from Θnat, the
wheel at p3 lifts off (n3 reaches 0) at a time set by K's own time scale,
and the two separate (correlation ≈ −0.8, docs/calibration.md has the
numbers). So both are fitted free, and Θnat is written only when its and
K's 95% intervals are within ±:data:`IDENTIFIED_HALF_WIDTH` of the values
and |correlation| < :data:`MAX_CORRELATION`; otherwise K is fitted with Θnat
held at the base robot's value and the spring torque is reported as what
the runs identify. Uncertainties: stds from the curvature of the
concentrated sum of squares (covariance 2·s²·H⁻¹); the 95% intervals of K
and Θnat fitted both free from the profile likelihood (the curvature's
intervals covered the truth in only 22-24 of 30 hidden-truth triples: the
sum of squares has neighbouring valleys, another contact-loss tick for
another spring; the profile's in 28 of 30, docs/calibration.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import stats
from scipy.optimize import brentq, minimize, minimize_scalar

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
T0_BEFORE_S = 0.4
T0_AFTER_S = 0.1
"""The contact-loss time is searched this far before and after the tick of ψ2's largest change [s]."""
T0_STEP_S = 1e-3
T0_COARSE_S = 5e-3
U_BOUNDS = (-1.5, 1.5)
"""ln(K/K_base): a spring 4.5 times softer or stiffer than the base robot's."""
NAT_BOUNDS = (-40.0, 40.0)
"""Θnat − Θnat_base [deg]."""
CHI2_1_95 = float(stats.chi2.ppf(0.95, 1))
IDENTIFIED_HALF_WIDTH = 0.10
"""Relative half-width of the 95% interval up to which both spring parameters count as identified."""
MAX_CORRELATION = 0.98
"""Beyond this |correlation| of K and Θnat the linearised interval is not trusted: Θnat is held."""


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
    """Δψ2(t) of transient ``i`` for a spring (K, Θnat); transients with the same conditions share one curve."""

    @lru_cache(maxsize=256)
    def by_inputs(k: float, nat: float, cond: TeeConditions, torque: float, speed: float,
                  dp: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        r = apply_overrides(robot, {"spring_stiffness_nm_per_deg": k, "spring_natural_angle_deg": nat})
        sc = build_step_curve(cond, r, torque, speed, pipe_diameter_m=dp)
        # time from the sphere leaving the edge (the jump the data shows), not from its centre reaching it
        release_s = cond.release_travel_m / speed if speed > 0 else 0.0
        grid = np.arange(sc.theta3_change_deg.shape[0], dtype=float) * sc.dt_s - release_s
        return grid, sc.theta3_change_deg * r.pot2_gear_ratio

    def curve(k: float, nat: float, i: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        x = tr[i]
        return by_inputs(k, nat, x.cond, x.torque_nm, round(x.speed_mps, 6), x.pipe_diameter_m)

    return curve


def _release_s(x: Transient) -> float:
    """How long after the head's centre reached the edge the sphere left it (Rr/v, sim/edge_release.py)."""
    return x.cond.release_travel_m / x.speed_mps if x.speed_mps > 0 else 0.0


def _concentrated(robot: RobotParams, tr: list[Transient]):  # type: ignore[no-untyped-def]
    """SSR(u, Θnat offset) with every transient's baseline and contact-loss time fitted *globally*.

    u = ln(K/K_base). The step starts with a kink between two ticks, so the
    sum of squares has a local minimum wherever the contact-loss time
    crosses a tick; a local optimiser over all parameters at once ends in
    one of them depending on where it starts (over hidden-truth runs that
    made the estimates scatter 1.5 times their intervals). So for each
    spring the time is scanned on the step model's own 1 ms grid (the
    baseline is then linear: the mean) and the best kept; the spring
    parameters are optimised over this concentrated SSR.
    """
    k0, nat0 = robot.spring_stiffness_nm_per_deg, robot.spring_natural_angle_deg
    curve = _curve_fn(robot, tr)
    offsets = np.arange(-T0_BEFORE_S, T0_AFTER_S + 1e-9, T0_COARSE_S)
    fine_offsets = np.arange(-T0_COARSE_S, T0_COARSE_S + 1e-9, T0_STEP_S)

    def evaluate(u: float, n: float) -> tuple[float, list[tuple[float, float]]]:
        k, nat = k0 * math.exp(u), nat0 + n
        total = 0.0
        nuisance: list[tuple[float, float]] = []
        for i, x in enumerate(tr):
            grid, step = curve(round(k, 12), round(nat, 9), i)
            t0s = x.jump_t_s + offsets
            ssr, base = _scan(x, grid, step, t0s)
            j = int(np.argmin(ssr))
            fine = t0s[j] + fine_offsets
            ssr, base = _scan(x, grid, step, fine)
            j = int(np.argmin(ssr))
            total += float(ssr[j])
            nuisance.append((float(base[j]), float(fine[j])))
        return total, nuisance

    return evaluate


def _scan(x: Transient, grid: NDArray[np.float64], step: NDArray[np.float64],
          t0s: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """SSR and best baseline of one transient for each contact-loss time in ``t0s``."""
    model = np.interp((x.t_s[None, :] - t0s[:, None]).ravel(), grid, step, left=0.0).reshape(t0s.shape[0], -1)
    resid = x.psi2_deg[None, :] - model
    base = resid.mean(axis=1)
    return np.sum((resid - base[:, None]) ** 2, axis=1), base


@dataclass(frozen=True)
class _Fit:
    u: float
    n: float
    ssr: float
    s2: float
    nuisance: list[tuple[float, float]]


def _fit(robot: RobotParams, tr: list[Transient], free_nat: bool) -> tuple[_Fit, Any]:
    """Least squares of the step model over every transient (Θnat held unless ``free_nat``), and its SSR function."""
    ssr_of = _concentrated(robot, tr)
    m = sum(x.t_s.shape[0] for x in tr)
    if free_nat:
        simplex = np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 8.0]])  # 10% in K, 8° in Θnat: the fit's scales
        res = minimize(lambda p: ssr_of(float(p[0]), float(p[1]))[0], np.zeros(2), method="Nelder-Mead",
                       bounds=[U_BOUNDS, NAT_BOUNDS],
                       options={"xatol": 1e-4, "fatol": 1e-6, "maxiter": 400, "initial_simplex": simplex})
        u, n = float(res.x[0]), float(res.x[1])
    else:
        one = minimize_scalar(lambda v: ssr_of(float(v), 0.0)[0], bounds=U_BOUNDS, method="bounded",
                              options={"xatol": 1e-5})
        u, n = float(one.x), 0.0
    ssr, nuisance = ssr_of(u, n)
    npar = 2 * len(tr) + (2 if free_nat else 1)
    return _Fit(u, n, ssr, ssr / max(m - npar, 1), nuisance), ssr_of


def _curvature_cov(ssr_of: Any, fit: _Fit, free_nat: bool) -> NDArray[np.float64]:
    """Covariance of (u, Θnat offset) as 2·s²·H⁻¹, H the concentrated SSR's Hessian by central differences.

    The nuisances are refitted globally at every point (:func:`_concentrated`),
    so the surface is smooth on the scale of the parameters' errors; the
    steps start at 2% in K and 1.5° in Θnat and are redone at one std.
    """
    steps = np.array([0.02, 1.5])
    cov = np.full((2, 2), np.nan)
    for _ in range(2):
        hu, hn = float(steps[0]), float(steps[1])

        def f(du: float, dn: float) -> float:
            return float(ssr_of(fit.u + du, fit.n + dn)[0])

        huu = (f(hu, 0) - 2 * fit.ssr + f(-hu, 0)) / hu**2
        if not free_nat:
            cov = np.array([[2 * fit.s2 / huu if huu > 0 else np.inf, 0.0], [0.0, 0.0]])
        else:
            hnn = (f(0, hn) - 2 * fit.ssr + f(0, -hn)) / hn**2
            hun = (f(hu, hn) - f(hu, -hn) - f(-hu, hn) + f(-hu, -hn)) / (4 * hu * hn)
            hess = np.array([[huu, hun], [hun, hnn]])
            det = huu * hnn - hun * hun
            cov = 2 * fit.s2 * np.linalg.inv(hess) if huu > 0 and det > 0 else np.full((2, 2), np.inf)
        if not np.all(np.isfinite(cov)):
            break
        steps = np.clip(np.sqrt(np.abs(np.diag(cov))), [2e-3, 0.2], [0.3, 20.0])
    return cov


def _profile_bounds(ssr_of: Any, fit: _Fit, which: int, sd: float, bounds: tuple[float, float]) -> tuple[float, float]:
    """95% profile-likelihood bounds of u (``which`` 0) or the Θnat offset (1): SSR(refitted) − SSR_min = χ²₁·s².

    Unlike the curvature, this follows the sum of squares into neighbouring
    valleys (another contact-loss tick for another spring) when the data
    allow them.
    """
    target = CHI2_1_95 * fit.s2
    other = (NAT_BOUNDS, fit.n, 25.0) if which == 0 else (U_BOUNDS, fit.u, 0.5)

    def prof(v: float) -> float:
        lo, hi = max(other[0][0], other[1] - other[2]), min(other[0][1], other[1] + other[2])
        f = (lambda w: ssr_of(v, w)[0]) if which == 0 else (lambda w: ssr_of(w, v)[0])
        return float(minimize_scalar(f, bounds=(lo, hi), method="bounded",
                                     options={"xatol": 1e-2 if which == 0 else 1e-4}).fun)

    best = fit.u if which == 0 else fit.n
    ends = []
    for sign in (-1.0, 1.0):
        step = 2.0 * sd
        far = best + sign * step
        while bounds[0] < far < bounds[1] and prof(far) - fit.ssr < target:
            step *= 1.6
            far = best + sign * step
        far = min(max(far, bounds[0]), bounds[1])
        if prof(far) - fit.ssr < target:
            ends.append(far)
            continue
        a, b = sorted((best, far))
        ends.append(float(brentq(lambda v: prof(v) - fit.ssr - target, a, b, xtol=0.05 * sd)))
    return ends[0], ends[1]


def _est(value: float, std: float, z: float = 1.96) -> Estimate:
    return Estimate(value, std, value - z * std, value + z * std)


def fit_spring(runs: list[RunRecord], robot: RobotParams) -> tuple[SpringFit | None, int]:
    """The spring fit over every usable transient of ``runs`` (None without one) and how many were found."""
    tr = [x for run in runs for x in find_transients(run, robot)]
    if not tr:
        return None, 0
    k0, nat0 = robot.spring_stiffness_nm_per_deg, robot.spring_natural_angle_deg
    theta4 = straight_posture(robot, tr[0].torque_nm, tr[0].pipe_diameter_m).theta4_deg
    held, ssr_held = _fit(robot, tr, free_nat=False)
    sd_u = math.sqrt(float(_curvature_cov(ssr_held, held, False)[0, 0]))
    stiffness = _k_estimate(k0, held.u, sd_u)
    fit = SpringFit(
        stiffness=stiffness,
        natural_angle=None,
        spring_torque_nm=Estimate(*(v * (nat0 - theta4) for v in (stiffness.value, stiffness.std, stiffness.low, stiffness.high))),
        both_free_correlation=None,
        residual_sigma_deg=math.sqrt(held.s2),
        transients=len(tr),
    )
    fit.contact_loss_odometry_m = [(x.run, t0 - _release_s(x), x.odometry_m)  # the head's centre at the edge
                                   for x, (_, t0) in zip(tr, held.nuisance, strict=True)]
    if len(tr) < 2:
        return fit, len(tr)
    free, ssr_free = _fit(robot, tr, free_nat=True)
    cov = _curvature_cov(ssr_free, free, True)
    if not np.all(np.isfinite(cov)):
        fit.both_free_correlation = 1.0  # flat along a direction: not identified at all
        return fit, len(tr)
    sd_u, sd_n = math.sqrt(float(cov[0, 0])), math.sqrt(float(cov[1, 1]))
    corr = float(cov[0, 1]) / (sd_u * sd_n)
    z = 1.96
    k2 = _k_estimate(k0, free.u, sd_u, z)
    nat = _est(nat0 + free.n, sd_n, z)
    fit.both_free = {"spring_stiffness_nm_per_deg": k2, "spring_natural_angle_deg": nat}
    fit.both_free_correlation = corr
    at_bound = not (U_BOUNDS[0] < free.u < U_BOUNDS[1] and NAT_BOUNDS[0] < free.n < NAT_BOUNDS[1])
    half = max(z * sd_u, z * sd_n / abs(nat.value))
    if not at_bound and abs(corr) < MAX_CORRELATION and half <= IDENTIFIED_HALF_WIDTH:
        lo_u, hi_u = _profile_bounds(ssr_free, free, 0, sd_u, U_BOUNDS)
        lo_n, hi_n = _profile_bounds(ssr_free, free, 1, sd_n, NAT_BOUNDS)
        k2 = Estimate(k2.value, k2.std, k0 * math.exp(min(lo_u, free.u - z * sd_u)), k0 * math.exp(max(hi_u, free.u + z * sd_u)))
        nat = Estimate(nat.value, nat.std, nat0 + min(lo_n, free.n - z * sd_n), nat0 + max(hi_n, free.n + z * sd_n))
        fit.both_free = {"spring_stiffness_nm_per_deg": k2, "spring_natural_angle_deg": nat}
        half = max((k2.high - k2.low) / 2 / k2.value, (nat.high - nat.low) / 2 / abs(nat.value))
        if half > IDENTIFIED_HALF_WIDTH:
            return fit, len(tr)  # the profile reaches further than the curvature said: Θnat held after all
        fit.stiffness, fit.natural_angle = k2, nat
        # the spring torque K·(Θnat − θ4(0)) and its std by the delta method (gradient in u and Θnat)
        torque = k2.value * (nat.value - theta4)
        grad = np.array([torque, k2.value])
        fit.spring_torque_nm = _est(torque, math.sqrt(max(float(grad @ cov @ grad), 0.0)))
        fit.contact_loss_odometry_m = [(x.run, t0 - _release_s(x), x.odometry_m)
                                       for x, (_, t0) in zip(tr, free.nuisance, strict=True)]
    return fit, len(tr)


def _k_estimate(k0: float, u: float, sd_u: float, z: float = 1.96) -> Estimate:
    """K from u = ln(K/K_base): the interval symmetric in ln K (``z`` std's each side)."""
    k = k0 * math.exp(u)
    return Estimate(k, k * sd_u, k * math.exp(-z * sd_u), k * math.exp(z * sd_u))

