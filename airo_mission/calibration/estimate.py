"""``calibrate``'s core: every estimate the runs allow, with its uncertainty, and what they do not identify.

The result is one JSON-ready document and the robot file written from it.
A value is *written* to the robot file only when the runs identify it and
the simulator has a parameter for it; everything else is reported
(measured but not a simulator parameter, or not identified, with the
reason), so the inspector knows what the calibrated file still takes from
the defaults.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from airo_mission.calibration.noise import Estimate, NoiseEstimate, estimate_noise, stretches
from airo_mission.calibration.runs import RunRecord, read_runs
from airo_mission.calibration.spring import SpringFit, fit_spring
from airo_mission.calibration.traction import estimate_friction, friction_sample_size
from airo_mission.errors import ConfigError
from airo_mission.mission.model import NoiseOptions, SimOptions
from airo_mission.robot.files import robot_file_text
from airo_mission.robot.geometry import straight_posture
from airo_mission.robot.params import RobotParams

__all__ = ["calibrate_runs", "calibration_robot_file", "MIN_SLIP_DRIVES"]

MIN_SLIP_DRIVES = 5
"""Below this many measured drives the slip scatter is reported, not written (its interval is too wide)."""


def _offsets(runs: list[RunRecord], robot: RobotParams) -> dict[str, Any]:
    """Pot offsets against the straight-pipe posture and the SEA law, and the joint's compliance to τ3."""
    rows: list[tuple[float, float, float]] = []  # (tau3d, mean psi1, mean psi2) per steady stretch
    for run in runs:
        c = run.columns
        for idx in stretches(run):
            if abs(float(c["speed_mps"][idx[0]])) > 0:
                rows.append((float(c["tau3d_nm"][idx[0]]), float(np.mean(c["psi1_deg"][idx])),
                             float(np.mean(c["psi2_deg"][idx]))))
    if not rows:
        return {}
    arr = np.asarray(rows)
    tau, p1, p2 = arr[:, 0], arr[:, 1], arr[:, 2]
    posture = straight_posture(robot, -1.0)
    # ψ1 against R1·(ψ2/R2 + τ3d/Ke): a ψ1 offset reads as a torque bias of the SEA
    off1 = p1 - robot.pot1_gear_ratio * (p2 / robot.pot2_gear_ratio + tau / robot.sea_stiffness_nm_per_deg)
    out: dict[str, Any] = {
        "psi1_offset_deg": _mean_est(off1),
        "psi2_offset_deg": _mean_est(p2[np.abs(tau + 1.0) < 1e-6] - posture.psi2_deg) if np.any(np.abs(tau + 1.0) < 1e-6) else None,
    }
    if np.ptp(tau) > 0.2:
        slope, intercept = np.polyfit(tau, p2, 1)
        resid = p2 - (slope * tau + intercept)
        se = math.sqrt(float(np.dot(resid, resid)) / max(len(tau) - 2, 1) / float(np.sum((tau - tau.mean()) ** 2)))
        out["joint_compliance_deg_per_nm"] = Estimate(float(slope) / robot.pot2_gear_ratio, se / robot.pot2_gear_ratio,
                                                      (float(slope) - 1.96 * se) / robot.pot2_gear_ratio,
                                                      (float(slope) + 1.96 * se) / robot.pot2_gear_ratio).as_dict()
    return {k: v for k, v in out.items() if v is not None}


def _mean_est(x: np.ndarray) -> dict[str, Any] | None:
    if x.size == 0:
        return None
    m = float(np.mean(x))
    se = float(np.std(x, ddof=1) / math.sqrt(x.size)) if x.size > 1 else math.nan
    return Estimate(m, se, m - 1.96 * se, m + 1.96 * se).as_dict()


def _slip(runs: list[RunRecord], spring: SpringFit | None) -> dict[str, Any] | None:
    """Slip of each run's first forward drive: the tee's known chainage against the odometry at contact loss."""
    if spring is None:
        return None
    by_run = {str(r.path): r for r in runs}
    fractions: list[float] = []
    for run_name, t0, _ in spring.contact_loss_odometry_m:
        run = by_run[run_name]
        c = run.columns
        odo = float(np.interp(t0, c["t_s"], c["odometry_m"]))
        # only a first approach: the robot has driven forward only, at one speed, since the start
        before = c["t_s"] <= t0
        speeds = c["speed_mps"][before]
        if odo <= 0 or np.any(speeds < 0) or len(set(np.round(speeds[speeds > 0], 6))) > 1 or run.loaded is None:
            continue
        from airo_mission.calibration.runs import tee_chainages_m

        chain = min((ch for _, ch, _ in tee_chainages_m(run.loaded.pipe)), key=lambda ch: abs(ch - odo)) if run.loaded.pipe else None
        if chain is not None:
            fractions.append(chain / odo - 1.0)
    if not fractions:
        return None
    n = len(fractions)
    from scipy import stats

    rms = math.sqrt(sum(f * f for f in fractions) / n)
    low, high = rms * math.sqrt(n / stats.chi2.ppf(0.975, n)), rms * math.sqrt(n / stats.chi2.ppf(0.025, n))
    return {"drives": n, "slip_fractions": fractions,
            "wheel_slip_sigma": Estimate(rms, rms / math.sqrt(2 * n), low, high).as_dict()}


def _noise_entries(noise: NoiseEstimate | None, written: dict[str, dict[str, Any]],
                   reported: dict[str, Any], missing: list[dict[str, str]]) -> None:
    """Pot noise (σ, AR(1), cross-correlation) into the document: written, reported, or why not identified.

    Split out of :func:`calibrate_runs` so each parameter family reads on its own; fills the three
    collections in place, in the order the document lists them.
    """
    if noise is None:
        missing.append({"name": "psi1_sigma_deg, psi2_sigma_deg", "why": "no steady straight stretch under torque "
                        "control of 1 s or more"})
    else:
        written["psi1_sigma_deg"] = {**noise.psi1_sigma_deg.as_dict(), "from": f"{noise.samples} samples, {noise.stretches} stretches"}
        written["psi2_sigma_deg"] = {**noise.psi2_sigma_deg.as_dict(), "from": f"{noise.samples} samples, {noise.stretches} stretches"}
        pooled = (noise.psi1_ar1.value + noise.psi2_ar1.value) / 2.0
        ar1_seen = noise.psi1_ar1.low > 0 and noise.psi2_ar1.low > 0
        written["ar1_coefficient"] = {"value": round(pooled, 4) if ar1_seen else 0.0, "std": noise.psi2_ar1.std,
                                      "ci95": [max(0.0, min(noise.psi1_ar1.low, noise.psi2_ar1.low)),
                                               max(noise.psi1_ar1.high, noise.psi2_ar1.high)],
                                      "from": "lag-1 autocorrelation of the residuals" + ("" if ar1_seen else
                                              "; both intervals include 0 (or below): white noise written")}
        reported["psi1_ar1"] = noise.psi1_ar1.as_dict()
        reported["psi2_ar1"] = noise.psi2_ar1.as_dict()
        reported["psi1_psi2_correlation"] = {**noise.cross_correlation.as_dict(), "note": "the simulator's two pots "
                                             "are independent: a correlation has no parameter to go to"}


def _spring_entries(spring: SpringFit | None, n_transients: int, robot: RobotParams, written: dict[str, dict[str, Any]],
                    reported: dict[str, Any], missing: list[dict[str, str]]) -> None:
    """The torsion spring (K, natural angle) from the contact-loss transients into the document.

    Split out of :func:`calibrate_runs` for the same reason as :func:`_noise_entries`; the natural angle
    is written only when the transients fix it, else it is held at the base value and said why.
    """
    if spring is None:
        missing.append({"name": "spring_stiffness_nm_per_deg, spring_natural_angle_deg",
                        "why": "no contact-loss transient recorded under torque control for 0.5 s after the jump "
                        "(drive past a tee's edge in a straight step: missions/calibration.yaml)"})
    else:
        written["spring_stiffness_nm_per_deg"] = {**spring.stiffness.as_dict(), "from": f"{n_transients} contact-loss transient(s)"
                                                  + ("" if spring.natural_angle else f", spring_natural_angle_deg held at "
                                                     f"{robot.spring_natural_angle_deg:g}")}
        reported["spring_torque_at_contact_loss_nm"] = spring.spring_torque_nm.as_dict()
        reported["transient_fit_residual_sigma_deg"] = spring.residual_sigma_deg
        if spring.both_free_correlation is not None:
            reported["spring_k_natural_angle_correlation"] = spring.both_free_correlation
        if spring.natural_angle is not None:
            written["spring_natural_angle_deg"] = {**spring.natural_angle.as_dict(), "from": f"{n_transients} contact-loss "
                                                   "transients, both spring parameters free"}
        else:
            both = {k: v.as_dict() for k, v in spring.both_free.items()}
            if both:
                reported["spring_both_free"] = {**both, "correlation": spring.both_free_correlation}
            corr = f"{spring.both_free_correlation:.3f}" if spring.both_free_correlation is not None else "(one transient)"
            missing.append({"name": "spring_natural_angle_deg", "why": "the runs' transients fix only the spring torque "
                            f"at contact loss (K and the natural angle fitted both free: correlation {corr}, 95% "
                            "intervals wider than ±10%): held at the base value, K fitted with it. Record contact "
                            "losses at a tee whose bending plane is vertical (missions/calibration.yaml)"})


def _slip_entries(slip: dict[str, Any] | None, written: dict[str, dict[str, Any]],
                  reported: dict[str, Any], missing: list[dict[str, str]]) -> None:
    """Wheel slip scatter into the document: written from :data:`MIN_SLIP_DRIVES` drives on, else reported."""
    if slip is not None:
        (written if slip["drives"] >= MIN_SLIP_DRIVES else reported)["wheel_slip_sigma"] = {
            **slip["wheel_slip_sigma"], "from": f"{slip['drives']} first drives against the tee's chainage"}
        reported["slip_fractions"] = slip["slip_fractions"]
        if slip["drives"] < MIN_SLIP_DRIVES:
            missing.append({"name": "wheel_slip_sigma", "why": f"{slip['drives']} drive(s) measured, fewer than "
                            f"{MIN_SLIP_DRIVES}: reported, not written"})
    else:
        missing.append({"name": "wheel_slip_sigma", "why": "no first drive ending at a recorded contact loss"})


def calibrate_runs(run_dirs: list[str | Path], base: RobotParams | None = None) -> dict[str, Any]:
    """Every estimate from ``run_dirs`` as one document (see the module docstring)."""
    if not run_dirs:
        raise ConfigError("calibrate needs at least one run directory")
    runs, repeated = read_runs(run_dirs)  # each run once: RUN RUN, or a copy, is not twice the data
    robot = base or next((r.loaded.robot for r in runs if r.loaded is not None), RobotParams())
    written: dict[str, dict[str, Any]] = {}
    reported: dict[str, Any] = {}
    missing: list[dict[str, str]] = []

    noise = estimate_noise(runs)
    _noise_entries(noise, written, reported, missing)
    spring, n_tr = fit_spring(runs, robot)
    _spring_entries(spring, n_tr, robot, written, reported, missing)
    _slip_entries(_slip(runs, spring), written, reported, missing)
    reported.update(_offsets(runs, robot))
    _traction(runs, robot, written, reported, missing)
    missing += [
        {"name": "firmware loop gains", "why": "not simulator parameters of a robot file (fixed in the firmware model)"},
        {"name": "pot offsets", "why": "measured (reported) but the simulator has no offset parameter"},
    ]
    return {"runs": [str(r.path) for r in runs], "repeated": repeated, "base": robot.name, "written": written,
            "reported": reported, "not_identified": missing}


def _traction(runs: list[RunRecord], robot: RobotParams, written: dict[str, dict[str, Any]],
              reported: dict[str, Any], missing: list[dict[str, str]]) -> None:
    """μ from the recorded traverses (``calibration/traction.py``): written only if pinned to ±10%."""
    loaded = next((r.loaded for r in runs if r.loaded is not None), None)
    options = loaded.mission.backend.options if loaded is not None else None
    noise = options.noise if isinstance(options, SimOptions) else NoiseOptions()  # the simulator's options carry it
    sigma_ln = noise.wall_friction_sigma_ln
    fr = estimate_friction(runs, robot, sigma_ln)
    held = ("wall_friction_sigma_ln, traverse_corner_resistance_n", "they act with μ through the same pass/jam "
            "outcomes (the critical μ is the corner's resistance plus the front body's weight over the wheels' "
            "pressing force): held at the base values")
    missing.append({"name": held[0], "why": held[1]})
    if fr is None:
        missing.append({"name": "wheel_wall_friction_coefficient", "why": "no traverse in these runs that says "
                        "something about traction (a pass, or a jam well inside the tee's allowed travel)"})
        return
    doc = fr.as_dict()
    if fr.relative_half_width() <= 0.10 and fr.value is not None:
        written["wheel_wall_friction_coefficient"] = {"value": fr.value, "std": (fr.high - fr.low) / 3.92,
                                                      "ci95": [fr.low, fr.high], "from": f"{fr.passes} passed and "
                                                      f"{fr.jams} jammed traverses (likelihood ratio)"}
        reported["wheel_wall_friction"] = doc
        return
    p_pass = float(stats.norm.sf((math.log(fr.critical_mu) - math.log(robot.wheel_wall_friction_coefficient)) / sigma_ln))
    need = friction_sample_size(min(max(p_pass, 0.05), 0.95), sigma_ln)
    reported["wheel_wall_friction"] = {**doc, "traverses_needed_for_10pct": need}
    bound = (f"95% interval {fr.low:.3g} .. {fr.high:.3g}" if fr.two_sided else
             f"only a bound: μ ≥ {fr.low:.3g}" if fr.jams == 0 else f"only a bound: μ ≤ {fr.high:.3g}")
    missing.append({"name": "wheel_wall_friction_coefficient", "why": f"{fr.passes} passed and {fr.jams} jammed "
                    f"traverse(s) give {bound} (σ(ln μ) {sigma_ln:g} per traverse); about {need} traverses at this "
                    "tee would pin it to ±10%: reported, not written"})


_NOISE = ("psi1_sigma_deg", "psi2_sigma_deg", "ar1_coefficient", "wheel_slip_sigma")


def calibration_robot_file(doc: dict[str, Any], name: str) -> str:
    """The robot file of a calibration document, each value commented with its interval and source."""
    params: dict[str, float] = {}
    noise: dict[str, float] = {}
    comments: dict[str, str] = {}
    for key, est in doc["written"].items():
        (noise if key in _NOISE else params)[key] = float(est["value"])
        low, high = est["ci95"]
        comments[key] = f"95% {low:.4g} .. {high:.4g}; {est['from']}"
    header = ["Robot file written by `airo-mission calibrate` (docs/calibration.md).",
              "Runs: " + ", ".join(doc["runs"]), "Not identified by these runs (base values kept):"]
    header += [f"  - {m['name']}: {m['why']}" for m in doc["not_identified"]]
    return robot_file_text(name, params, noise, comments, header="\n".join(header))
