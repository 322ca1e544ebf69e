"""``transient --plot``: n3(t), Δθ3(t) and Δψ2(t) of the contact-loss response, one panel each (Figs 7-9).

The report gives Δθ3 and Δψ2 at the paper's detection time (0.2 s); the
plot shows how they build up: at each time the drop of n3 since t = 0 is
turned into rubber restoration and Δθ3 exactly as the report does at 0.2 s
(:mod:`airo_mission.backends.sim.transient`: eq. 12 with both of link 3's
wheels, Δψ2 = R2·Δθ3 by eq. 2), so the curves pass through the printed
numbers (marked at 0.2 s). Written atomically, only to a name ending in
.png, .pdf or .svg (:mod:`airo_mission.output_files`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from airo_mission.output_files import save_figure_atomic
from airo_mission.robot.params import RobotParams

__all__ = ["plot_transient", "angle_curves_deg"]


def angle_curves_deg(rep: dict[str, Any], robot: RobotParams) -> tuple[list[float], list[float]]:
    """Δθ3(t) and Δψ2(t) [deg] on the report's time grid (NaN where the model gives no finite value)."""
    from airo_mission.backends.sim.rubber import joint_angle_change_deg, restoration_m

    n0 = float(rep["n3_N"][0])
    theta: list[float] = []
    for n in rep["n3_N"]:
        try:
            d = restoration_m(n0, max(float(n), 0.0), robot)
            value = float(joint_angle_change_deg(d, d, robot))
        except (ValueError, ZeroDivisionError, OverflowError):
            value = math.nan
        theta.append(value if math.isfinite(value) else math.nan)
    return theta, [v * robot.pot2_gear_ratio for v in theta]


def plot_transient(runs: Sequence[tuple[dict[str, Any], RobotParams]], path: str | Path, sweep_name: str) -> Path:
    """Three stacked panels sharing the time axis, one line per run (per sweep value)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from airo_mission.backends.sim.transient import DETECTION_TIME_S

    fig = Figure(figsize=(6.4, 7.2))
    FigureCanvasAgg(fig)
    ax_n3, ax_th, ax_psi = fig.subplots(3, 1, sharex=True)
    for rep, robot in runs:
        if sweep_name:
            label = f"{sweep_name} = {rep['params']['sweep']['value']:g}"
        else:
            label = f"γ = {rep['params']['gamma_deg']:g}°"
        theta, psi = angle_curves_deg(rep, robot)
        (line,) = ax_n3.plot(rep["t_s"], rep["n3_N"], label=label)
        ax_th.plot(rep["t_s"], theta, color=line.get_color())
        ax_psi.plot(rep["t_s"], psi, color=line.get_color())
        ax_th.plot([DETECTION_TIME_S], [rep["delta_theta3_deg"]], "o", color=line.get_color())
        ax_psi.plot([DETECTION_TIME_S], [rep["delta_psi2_deg"]], "o", color=line.get_color())
    for ax in (ax_n3, ax_th, ax_psi):
        ax.axvline(DETECTION_TIME_S, color="0.6", linestyle="--", linewidth=0.8)
        ax.grid(True, alpha=0.3)
    ax_n3.set_ylabel("normal force $n_3$ [N]")
    ax_th.set_ylabel(r"$\Delta\theta_3$ [deg]")
    ax_psi.set_ylabel(r"$\Delta\psi_2$ [deg]")
    ax_psi.set_xlabel("time after contact loss [s] (dots: the reported values at 0.2 s)")
    ax_n3.set_title("Head wheel contact loss: $n_3$(t), Δθ3, Δψ2 (eqs 9-12)")
    ax_n3.legend(fontsize=8)
    fig.tight_layout()
    return save_figure_atomic(fig, path)
