"""Wheel-wall friction μ from the T-branch traverses a run recorded: what passes and jams say about it.

The simulator decides each traverse once, when the joint starts bending
(``backends/sim/traverse.py``): a switch before the edge is a false
trigger, one beyond the tee's allowed travel is late, and otherwise the
wheel pairs in contact must deliver μ·pairs·N_pair ≥ the force to push the
front body round the corner (``backends/sim/traction.py``), with μ drawn
per traverse from a lognormal around the robot's nominal μ̄
(σ(ln μ) = ``wall_friction_sigma_ln``). A failure shows only as a jam
(the joint blocked or the robot stalled in the traverse phase).

From a record: each ``traverse`` phase of a T-branch step (the engine's
events) with its odometry at the switch against the tee's known chainage
(the head's travel past the edge) and its outcome (``traversed`` or not).
Only switches from just before the edge (by the odometry: the slip's
:data:`TRAVEL_MARGIN_M`; a detection normally comes just after the real
contact loss, a noise trigger anywhere on the approach) to well inside the
allowed travel (the same margin) are used: there a pass says this
traverse's μ ≥ μc and a jam says μ < μc. A jam near or beyond the allowed
travel, or well before the edge, may be late or a false trigger and says
nothing about μ; passes there are dropped too, so the selection depends on the travel alone, not on the
outcome (keeping every pass but only some jams would bias μ̄ upwards). μc comes from
the simulator's own :func:`traction_budget` (the root of its margin in μ,
:func:`scipy.optimize.brentq`), so the estimate follows the model.

μ̄ is the maximum-likelihood value of these censored observations with
σ(ln μ) held at the run's value (:func:`scipy.optimize.minimize_scalar`),
its 95% interval from the likelihood ratio (a drop of χ²₁(0.95)/2 = 1.92).
With only passes (or only jams) the interval is one-sided: a bound. Each
traverse carries little information (a yes/no on a spread of 0.3 in ln μ),
so a few runs bound μ̄ but do not pin it: docs/calibration.md has the
numbers. The corner resistance and σ(ln μ) act with μ̄ through the same
outcomes and are held at the base values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import optimize, stats

from airo_mission.backends.sim.course_geometry import tee_conditions
from airo_mission.backends.sim.traction import tee_normal_force_n, traction_budget
from airo_mission.backends.sim.traverse import allowed_travel_m
from airo_mission.calibration.runs import RunRecord, tee_chainages_m
from airo_mission.engine.view import fold
from airo_mission.robot.geometry import straight_posture
from airo_mission.robot.params import RobotParams

__all__ = ["TraverseObservation", "TractionEstimate", "traverse_observations", "estimate_friction", "friction_sample_size",
           "TRAVEL_MARGIN_M"]

TRAVEL_MARGIN_M = 0.008
"""Odometry uncertainty of the head's travel past the edge (≈ 2σ of 1% slip over the ~0.5 m approach) [m]."""
LR_DROP = float(stats.chi2.ppf(0.95, 1)) / 2.0
MU_RANGE = (1e-3, 2.0)
"""The robot file's range of ``wheel_wall_friction_coefficient``."""


@dataclass(frozen=True)
class TraverseObservation:
    run: str
    t_s: float
    past_edge_m: float
    passed: bool
    critical_mu: float
    """μ below which the simulator's traction budget fails at this tee (inf: never enough)."""


@dataclass(frozen=True)
class TractionEstimate:
    value: float | None
    low: float
    high: float
    sigma_ln: float
    passes: int
    jams: int
    dropped: int
    critical_mu: float
    """The median critical μ of the traverses used (where one traverse says the most)."""

    @property
    def two_sided(self) -> bool:
        return self.value is not None and self.low > MU_RANGE[0] and self.high < MU_RANGE[1]

    def as_dict(self) -> dict[str, Any]:
        return {"value": self.value, "ci95": [self.low, self.high], "sigma_ln_held": self.sigma_ln,
                "critical_mu": self.critical_mu, "traverses_passed": self.passes, "traverses_jammed": self.jams,
                "traverses_dropped": self.dropped}

    def relative_half_width(self) -> float:
        """Half the interval's width over the value (inf when only a bound)."""
        return (self.high - self.low) / 2.0 / self.value if self.value and self.two_sided else math.inf


def _critical_mu(cond: Any, robot: RobotParams, torque_nm: float, pipe_diameter_m: float) -> float:
    # the pair's normal force and the bend reaction at this tee, as the plant computes them
    # (with nothing in front the head spring presses nothing: the smaller settled n3)
    normal_n = tee_normal_force_n(cond, robot, torque_nm, pipe_diameter_m)

    def margin(mu: float) -> float:
        return traction_budget(cond, robot, mu, normal_n, torque_nm).margin_n

    lo, hi = 1e-6, 10.0
    if margin(lo) >= 0.0:
        return 0.0
    if margin(hi) < 0.0:
        return math.inf
    return float(optimize.brentq(margin, lo, hi, xtol=1e-9))


def _turn_odometry_m(run: RunRecord, t0_s: float, t1_s: float, theta3_straight_deg: float) -> float:
    """Odometry when the joint first bends past its straight-pipe angle in [t0, t1] (NaN if it never does).

    The simulator decides a traverse there, not at the switch (``Plant.update_pending``): the
    head travels on while angle control brings θ3 back through the straight posture.
    """
    t = run.t_s
    theta3 = run.columns.get("theta3_deg")
    odo = run.columns.get("odometry_m")
    if theta3 is None or odo is None:
        return math.nan
    rows = np.flatnonzero((t >= t0_s) & (t <= t1_s))
    above = theta3[rows] >= theta3_straight_deg
    # angle control first pulls θ3 below the straight angle (the dropped head had raised it); the
    # decision is the crossing back up: the first row above after one below (the first row if none is below)
    below = np.flatnonzero(~above)
    if below.size:
        after = np.flatnonzero(above[below[0]:])
        return float(odo[rows[below[0] + after[0]]]) if after.size else math.nan
    return float(odo[rows[0]]) if rows.size else math.nan


def traverse_observations(run: RunRecord, robot: RobotParams) -> tuple[list[TraverseObservation], int]:
    """The traverses of one run that say something about μ, and how many were dropped (late, false, unclear)."""
    loaded = run.loaded
    if loaded is None or loaded.pipe is None:
        return [], 0
    tees = tee_chainages_m(loaded.pipe)
    if not tees:
        return [], 0
    dp = loaded.pipe.inner_diameter_m
    torque_nm = loaded.mission.control.torque_nm
    theta3_straight_deg = straight_posture(robot, torque_nm, dp).theta3_deg
    out: list[TraverseObservation] = []
    dropped = 0
    for ph in fold(run.events).phases:  # the run's one fold (engine/view.py): its traverses, entered to ended
        if ph.phase != "traverse" or ph.ended_t_s is None:
            continue
        odo = ph.distance_m
        _, chain, tee = min(tees, key=lambda x: abs(x[1] - odo))
        cond = tee_conditions(tee, robot, dp)
        past = odo - chain
        passed = ph.trigger == "traversed"
        # the simulator decides when the joint starts to bend, some travel after the switch: that travel
        # must be inside the allowed travel too (else a jam may be late, not a traction failure)
        turn = _turn_odometry_m(run, ph.t_s, ph.ended_t_s, theta3_straight_deg) - chain
        # the same band for passes and jams: selecting on the travel alone keeps the sample unbiased in μ
        inside = (-TRAVEL_MARGIN_M <= past and math.isfinite(turn)
                  and turn <= allowed_travel_m(cond) - TRAVEL_MARGIN_M)
        if inside:
            out.append(TraverseObservation(str(run.path), ph.t_s, past, passed,
                                           _critical_mu(cond, robot, torque_nm, dp)))
        else:
            dropped += 1
    return out, dropped


def _log_likelihood(log_mu: float, obs: list[TraverseObservation], sigma_ln: float) -> float:
    total = 0.0
    for o in obs:
        if o.critical_mu <= 0.0 or math.isinf(o.critical_mu):
            continue  # always passes / never can: no information on μ
        z = (math.log(o.critical_mu) - log_mu) / sigma_ln
        total += float(stats.norm.logsf(z) if o.passed else stats.norm.logcdf(z))
    return total


def estimate_friction(runs: list[RunRecord], robot: RobotParams, sigma_ln: float) -> TractionEstimate | None:
    """μ̄ with its likelihood-ratio 95% interval from every usable traverse (None without one)."""
    obs: list[TraverseObservation] = []
    dropped = 0
    for run in runs:
        o, d = traverse_observations(run, robot)
        obs += o
        dropped += d
    informative = [o for o in obs if 0.0 < o.critical_mu < math.inf]
    if not informative or sigma_ln <= 0.0:
        return None
    lo, hi = math.log(MU_RANGE[0]), math.log(MU_RANGE[1])
    res = optimize.minimize_scalar(lambda x: -_log_likelihood(x, informative, sigma_ln), bounds=(lo, hi),
                                   method="bounded", options={"xatol": 1e-6})
    best_x, best_ll = float(res.x), -float(res.fun)

    def drop(x: float) -> float:
        return best_ll - _log_likelihood(x, informative, sigma_ln) - LR_DROP

    low = math.exp(optimize.brentq(drop, lo, best_x)) if drop(lo) > 0 else MU_RANGE[0]
    high = math.exp(optimize.brentq(drop, best_x, hi)) if drop(hi) > 0 else MU_RANGE[1]
    passes = sum(o.passed for o in informative)
    jams = len(informative) - passes
    value = math.exp(best_x) if passes and jams else None  # all one way: the likelihood has no maximum inside
    return TractionEstimate(value, low, high, sigma_ln, passes, jams, dropped + len(obs) - len(informative),
                            float(np.median([o.critical_mu for o in informative])))


def friction_sample_size(p_pass: float, sigma_ln: float, rel_half_width: float = 0.10) -> int:
    """Traverses at one tee needed for a 95% interval of ±``rel_half_width`` on μ̄ (Fisher information of a probit)."""
    z = float(stats.norm.ppf(p_pass))
    info = float(stats.norm.pdf(z)) ** 2 / (p_pass * (1.0 - p_pass)) / sigma_ln**2
    sd_needed = math.log1p(rel_half_width) / 1.96
    return int(np.ceil(1.0 / (info * sd_needed**2)))
