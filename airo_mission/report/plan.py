"""The route as a plan view: the pipe's centre line, the robot's path on it, a marker per observation.

A schematic plan, as crawler-inspection software draws one: the centre line
is unrolled into the drawing plane, each bend turning it by its angle (left
for a bend plane within ±90°, right otherwise) and each tee by 90° when the
robot changes legs, with the leg not taken drawn as a stub. A vertical pipe
is drawn like a horizontal one; the labels give each feature's angle, plane
and inclination. Positions along the line are chainage (``lay_out``), so an
observation's marker sits at its odometry distance.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence

import numpy as np

from airo_mission.escaping import terminal
from airo_mission.mission.pipe import PipeBend, PipeNetwork, PipeStraight, PipeTee
from airo_mission.telemetry.causes import lay_out
from airo_mission.telemetry.observations import Observation

__all__ = ["centre_line", "plan_png", "MARKER_COLOURS"]

#: Marker colour per observation kind (the table uses the same).
MARKER_COLOURS = {
    "start": "tab:green", "end": "tab:green", "inspection": "tab:blue", "bend": "0.35", "tee": "tab:purple",
    "failed attempt": "tab:red", "step failed": "tab:red", "fault": "black", "operator": "tab:orange",
    "capture": "tab:cyan",
}


def centre_line(pipe: PipeNetwork, step_m: float = 0.01) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    """(chainage, x, y) samples of the drawn centre line, and the stubs of the tee legs not taken."""
    s_list, x_list, y_list = [0.0], [0.0], [0.0]
    stubs: list[tuple[tuple[float, float], tuple[float, float]]] = []
    heading, x, y = 0.0, 0.0, 0.0
    for span in lay_out(pipe):
        p = span.params
        s0 = span.start_m
        if isinstance(p, PipeBend):
            turn = math.radians(p.angle_deg) * (1.0 if abs(p.plane_deg) <= 90.0 else -1.0)
            n = max(2, int(span.length_m / step_m))
            for k in range(1, n + 1):
                f = k / n
                # integrate the arc in small chords (exact enough for a drawing)
                ds = span.length_m / n
                hm = heading + turn * (f - 0.5 / n)
                x, y = x + ds * math.cos(hm), y + ds * math.sin(hm)
                s_list.append(s0 + span.length_m * f)
                x_list.append(x)
                y_list.append(y)
            heading += turn
        elif isinstance(p, PipeTee):
            half = span.length_m / 2.0
            xm, ym = x + half * math.cos(heading), y + half * math.sin(heading)
            s_list.append(s0 + half)
            x_list.append(xm)
            y_list.append(ym)
            if p.turns:
                stub = heading  # the leg straight on, not taken
                heading += math.pi / 2.0
            else:
                stub = heading + math.pi / 2.0  # the branch, not taken
            stubs.append(((xm, ym), (xm + 2 * half * math.cos(stub), ym + 2 * half * math.sin(stub))))
            x, y = xm + half * math.cos(heading), ym + half * math.sin(heading)
            s_list.append(span.end_m)
            x_list.append(x)
            y_list.append(y)
        else:
            x, y = x + span.length_m * math.cos(heading), y + span.length_m * math.sin(heading)
            s_list.append(span.end_m)
            x_list.append(x)
            y_list.append(y)
    return np.array(s_list), np.array(x_list), np.array(y_list), stubs


def _feature_labels(pipe: PipeNetwork) -> list[tuple[float, str]]:
    out = []
    for span in lay_out(pipe):
        p = span.params
        if isinstance(p, PipeBend):
            out.append((span.start_m + span.length_m / 2, f"bend {p.angle_deg:g}° (plane {p.plane_deg:g}°)"))
        elif isinstance(p, PipeTee):
            out.append((span.start_m + span.length_m / 2, f"tee {p.entry}→{p.exit}"))
        elif isinstance(p, PipeStraight) and p.inclination_deg:
            out.append((span.start_m + span.length_m / 2, f"{p.inclination_deg:+g}° incline"))
    return out


def plan_png(
    pipe: PipeNetwork | None, odometry_m: Sequence[float], rows: Sequence[Observation], dpi: int = 110
) -> bytes:
    """The plan view as PNG bytes; without a pipe network the route is drawn as one straight line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    odo = np.asarray([v for v in odometry_m if math.isfinite(v)], dtype=float)
    reach = float(odo.max()) if odo.size else max((r.distance_m for r in rows), default=1.0)
    if pipe is not None:
        s, x, y, stubs = centre_line(pipe)
    else:
        length = max(reach, 0.1)
        s, x, y, stubs = np.array([0.0, length]), np.array([0.0, length]), np.array([0.0, 0.0]), []
    fig, ax = plt.subplots(figsize=(8, 5.5))
    ax.plot(x, y, color="0.75", lw=9, solid_capstyle="butt", label="pipe (centre line)", zorder=1)
    for (a, b) in stubs:
        ax.plot([a[0], b[0]], [a[1], b[1]], color="0.85", lw=9, solid_capstyle="butt", zorder=0)
    if odo.size:
        lo, hi = max(float(odo.min()), 0.0), min(float(odo.max()), float(s[-1]))
        path_s = np.linspace(lo, hi, max(2, int((hi - lo) / 0.005)))
        ax.plot(np.interp(path_s, s, x), np.interp(path_s, s, y), color="tab:orange", lw=3,
                label=f"robot's path ({lo:.2f}-{hi:.2f} m)", zorder=2)
        end = float(odo[-1])
        ax.plot(np.interp(end, s, x), np.interp(end, s, y), marker="s", color="tab:orange", ms=9, zorder=4,
                label=f"final position ({end:.2f} m)")
    if pipe is not None:
        for at, text in _feature_labels(pipe):
            ax.annotate(text, (float(np.interp(at, s, x)), float(np.interp(at, s, y))), xytext=(8, -14),
                        textcoords="offset points", fontsize=7, color="0.3")
    seen: dict[tuple[int, int], int] = {}
    for i, r in enumerate(rows, 1):
        if not math.isfinite(r.distance_m):
            continue
        px, py = float(np.interp(r.distance_m, s, x)), float(np.interp(r.distance_m, s, y))
        key = (round(px * 50), round(py * 50))  # markers within 2 cm share a stack of labels
        k = seen.get(key, 0)
        seen[key] = k + 1
        colour = MARKER_COLOURS.get(r.kind, "tab:gray")
        ax.plot(px, py, "o", color=colour, ms=6, zorder=5)
        ax.annotate(str(i), (px, py), xytext=(6 + 12 * k, 6), textcoords="offset points", fontsize=8,
                    color=colour, weight="bold", zorder=6)
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.15)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    # the name through the terminal rule: a control character would reach the terminal in matplotlib's glyph warning
    title = f"plan view of {terminal(pipe.name)}" if pipe is not None else "route (pipe network not recorded: drawn straight)"
    ax.set_title(title + " — numbers are rows of the observations table", fontsize=10)
    ax.legend(loc="best", fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    return buf.getvalue()
