"""A recorded run beside the simulator's prediction of it: per step, and traces against distance.

The prediction is a dry-run of the run's own ``mission.yaml`` (its
detector, trajectory, torques; the robot file or ``--set`` values given,
else the mission's robot) with a seed of its own: the simulator's noise and
slip draws are not the robot's, so a prediction that used the record's
seed would only be the same dice again. Differences in the per-step table
(duration, attempts, detection time after the step's start, Δψ2 at the
detection) and in the residual statistics of ψ1, ψ2, θ3, τ3 against
distance show where the model is wrong; noise alone gives residuals of
about √2·σ with no bias.

Traces are compared on the robot's first pass over each chainage (the
forward drive that first reached it): back-offs and returns go over the
same metres again, and another attempt count would pair different passes.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from airo_mission.calibration.runs import RunRecord, read_run, telemetry_arrays
from airo_mission.calibration.settings import apply_settings
from airo_mission.errors import ConfigError
from airo_mission.robot.files import RobotSettings
from airo_mission.telemetry.run_files import read_summary

__all__ = ["compare_run", "TRACES", "first_pass"]

TRACES = ("psi1_deg", "psi2_deg", "theta3_deg", "tau3_nm")
GRID_M = 0.0025


def first_pass(odometry_m: NDArray[np.float64]) -> NDArray[np.intp]:
    """Indices where the odometry sets a new maximum (the first pass over each chainage)."""
    best = np.maximum.accumulate(odometry_m)
    new = np.concatenate(([True], odometry_m[1:] > best[:-1] + 1e-9))
    return np.nonzero(new)[0]


def _traces(columns: dict[str, NDArray[np.float64]]) -> dict[str, NDArray[np.float64]]:
    idx = first_pass(columns["odometry_m"])
    return {c: columns[c][idx] for c in ("odometry_m", *TRACES)}


def _residuals(rec: dict[str, NDArray[np.float64]], pred: dict[str, NDArray[np.float64]]) -> tuple[dict[str, Any], NDArray[np.float64]]:
    lo = max(float(rec["odometry_m"][0]), float(pred["odometry_m"][0]))
    hi = min(float(rec["odometry_m"][-1]), float(pred["odometry_m"][-1]))
    if hi - lo < 4 * GRID_M:
        return {}, np.zeros(0)
    grid = np.arange(lo, hi, GRID_M)
    stats: dict[str, Any] = {}
    for c in TRACES:
        r = np.interp(grid, rec["odometry_m"], rec[c]) - np.interp(grid, pred["odometry_m"], pred[c])
        r = r[np.isfinite(r)]
        if r.size == 0:
            continue
        stats[c] = {"mean": float(np.mean(r)), "std": float(np.std(r)), "rms": float(math.sqrt(np.mean(r * r))),
                    "max_abs": float(np.max(np.abs(r))), "points": int(r.size)}
    return stats, grid


def _step_rows(recorded: dict[str, Any], predicted: dict[str, Any]) -> list[dict[str, Any]]:
    rows = []
    pred_steps = {s["index"]: s for s in predicted.get("steps", [])}
    for s in recorded.get("steps", []):
        p = pred_steps.get(s["index"], {})

        def det(step: dict[str, Any]) -> tuple[float | None, float | None]:
            d = (step.get("detections") or [None])[0]
            if not d:
                return None, None
            return float(d["t_s"]) - float(step.get("started_s", 0.0)), d.get("delta_psi2_deg")

        rt, rd = det(s)
        pt, pd = det(p) if p else (None, None)
        rows.append({"index": s["index"], "kind": s["kind"],
                     "recorded": {"result": s["result"], "attempts": s["attempts"], "duration_s": s["duration_s"],
                                  "first_detection_after_start_s": rt, "delta_psi2_deg": rd},
                     "predicted": {"result": p.get("result"), "attempts": p.get("attempts"),
                                   "duration_s": p.get("duration_s"), "first_detection_after_start_s": pt,
                                   "delta_psi2_deg": pd}})
    return rows


def compare_run(run_dir: str | Path, settings: RobotSettings | None = None, *, seed: int | None = None,
                plot: str | Path | None = None) -> dict[str, Any]:
    """The comparison document of one run directory; ConfigError (exit 2) for a directory it cannot use."""
    from airo_mission.engine.session import execute

    run: RunRecord = read_run(run_dir)
    if run.loaded is None:
        raise ConfigError(f"{run_dir}: cannot compare: {run.mission_error}")
    recorded = read_summary(run.path, run.run_id)  # another run's summary: refused
    if not isinstance(recorded, dict) or "steps" not in recorded:
        raise ConfigError(f"{run_dir}: cannot compare: no summary.json (rebuild it with `airo-mission summarize {run_dir}`)")
    loaded = apply_settings(run.loaded, settings)
    rec_seed = recorded.get("seed")
    pred_seed = seed if seed is not None else (int(rec_seed) + 1 if isinstance(rec_seed, int) else 1)
    result = execute(loaded, backend_name="sim", record=False, seed=pred_seed)
    pred_cols, _, _ = telemetry_arrays(result.telemetry_lines, "<prediction>")
    rec_tr, pred_tr = _traces(run.columns), _traces(pred_cols)
    stats, _ = _residuals(rec_tr, pred_tr)
    doc: dict[str, Any] = {
        "run": str(run.path), "mission": recorded.get("mission"), "prediction_seed": pred_seed,
        "robot": settings.source if settings is not None and settings.source else "the mission's robot",
        "result": {"recorded": recorded.get("result"), "predicted": result.summary.get("result")},
        "steps": _step_rows(recorded, result.summary),
        "residuals": stats,
    }
    if plot is not None:
        _plot(rec_tr, pred_tr, doc, Path(plot))
        doc["plot"] = str(plot)
    return doc


def _plot(rec: dict[str, NDArray[np.float64]], pred: dict[str, NDArray[np.float64]], doc: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = {"psi1_deg": "ψ1 [deg]", "psi2_deg": "ψ2 [deg]", "theta3_deg": "θ3 [deg]", "tau3_nm": "τ3 [Nm]"}
    fig, axes = plt.subplots(len(TRACES), 1, figsize=(8.0, 9.0), sharex=True)
    for ax, c in zip(axes, TRACES, strict=True):
        ax.plot(rec["odometry_m"], rec[c], label="recorded", linewidth=0.9)
        ax.plot(pred["odometry_m"], pred[c], label="predicted", linewidth=0.9, alpha=0.8)
        s = doc["residuals"].get(c)
        if s:
            ax.set_title(f"residual mean {s['mean']:+.3f}, rms {s['rms']:.3f}", fontsize=8, loc="right")
        ax.set_ylabel(labels[c])
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("distance along the pipe, first pass (odometry) [m]")
    fig.suptitle(f"{doc['mission']}: recorded vs predicted ({doc['robot']})", fontsize=10)
    fig.tight_layout()
    try:
        fig.savefig(path)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"-o {path}: cannot write: {exc}") from None
    finally:
        plt.close(fig)

