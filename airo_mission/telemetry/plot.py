"""A run as the paper's Fig. 13: joint angles, torques, Δψ2 against its threshold, and states.

Matplotlib with the Agg backend (no display needed). The threshold comes
from the ``detector_armed`` events (it may change per attempt), detections
are marked on the Δψ2 panel, and the bottom panel shows which state was
active when.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

from airo_mission.errors import ConfigError
from airo_mission.telemetry.run_dir import EVENTS_FILE, SUMMARY_FILE, TELEMETRY_FILE

__all__ = ["plot_run", "read_telemetry", "read_events"]


def read_telemetry(run_dir: Path) -> dict[str, list[Any]]:
    """Columns of ``telemetry.csv``: floats, except ``state`` and ``mode``."""
    path = Path(run_dir) / TELEMETRY_FILE
    try:
        with open(path, encoding="utf-8", newline="") as f:
            reader = csv.reader(f)
            header = next(reader)
            cols: dict[str, list[Any]] = {h: [] for h in header}
            rows = list(reader)
    except (OSError, StopIteration) as exc:
        raise ConfigError(f"{path}: cannot read telemetry ({exc})") from None
    if rows and len(rows[-1]) != len(header):
        rows.pop()  # a crash can leave a partial last line
    try:
        for row in rows:
            for h, v in zip(header, row, strict=True):
                cols[h].append(v if h in ("state", "mode") else float(v))
    except ValueError as exc:
        raise ConfigError(f"{path}: malformed telemetry ({exc})") from None
    return cols


def read_events(run_dir: Path) -> list[dict[str, Any]]:
    path = Path(run_dir) / EVENTS_FILE
    if not path.exists():
        return []
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            break  # a crash can leave a partial last line
    return out


def _segments(t: list[float], states: list[str]) -> list[tuple[str, float, float]]:
    segs: list[tuple[str, float, float]] = []
    for ti, s in zip(t, states, strict=True):
        if segs and segs[-1][0] == s:
            segs[-1] = (s, segs[-1][1], ti)
        else:
            segs.append((s, ti, ti))
    return segs


def _threshold_lines(ax: Any, armed: list[dict[str, Any]], key: str, t_end: float, color: str, label: str) -> bool:
    """Each armed attempt's threshold ``key`` from its arming to the next one; False if none has it."""
    with_key = [e for e in armed if (e.get("params") or {}).get(key) is not None]
    for i, e in enumerate(with_key):
        end = with_key[i + 1]["t_s"] if i + 1 < len(with_key) else t_end
        ax.hlines(e["params"][key], e["t_s"], end, colors=color, linestyles=":", label=label if i == 0 else None)
    return bool(with_key)


def _sigma_statistic(ax: Any, t: list[float], cols: dict[str, list[Any]], armed: list[dict[str, Any]]) -> None:
    """A σ-scaled detector's statistic and threshold on a second axis (its units are not degrees)."""
    if "detector_statistic" not in cols or not any("threshold_sigma" in (e.get("params") or {}) for e in armed):
        return
    twin = ax.twinx()
    twin.plot(t, cols["detector_statistic"], color="tab:green", lw=0.9, label="statistic")
    _threshold_lines(twin, armed, "threshold_sigma", t[-1], "tab:green", "threshold [σ]")
    detector = next(e.get("detector", "detector") for e in armed if "threshold_sigma" in (e.get("params") or {}))
    twin.set_ylabel(f"{detector} statistic [σ]")
    twin.legend(loc="upper right", fontsize=8)


def plot_run(run_dir: Path, output: Path | None = None) -> Path:
    """Write the PNG (default ``RUN_DIR/plot.png``) and return its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir}: not a run directory")
    cols = read_telemetry(run_dir)
    if not cols.get("t_s"):
        raise ConfigError(f"{run_dir}: telemetry has no rows to plot")
    events = read_events(run_dir)
    t = cols["t_s"]
    title = run_dir.name
    summary_path = run_dir / SUMMARY_FILE
    if summary_path.exists():
        try:
            s = json.loads(summary_path.read_text(encoding="utf-8"))
            title = f"{s.get('mission', title)}: {s.get('result', '?')}"
        except json.JSONDecodeError:
            pass

    fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True, height_ratios=[3, 3, 3, 1.4])
    ax = axes[0]
    ax.plot(t, cols["theta3in_deg"], label="θ3in", lw=1)
    ax.plot(t, cols["theta3_deg"], label="θ3", lw=1)
    theta3d = [v if m == "ANGLE" else math.nan for v, m in zip(cols["theta3d_deg"], cols["mode"], strict=True)]
    ax.plot(t, theta3d, "--", label="θ3d (angle control)", lw=1)
    ax.set_ylabel("angle [deg]")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title)

    ax = axes[1]
    tau3d = [v if m == "TORQUE" else math.nan for v, m in zip(cols["tau3d_nm"], cols["mode"], strict=True)]
    ax.plot(t, tau3d, "--", label="τ3d", lw=1)
    ax.plot(t, cols["tau3_nm"], label="τ3", lw=0.6, alpha=0.7)
    ax.plot(t, cols["tau3_filtered_nm"], label="τ3f (RC filter)", lw=1.2)
    ax.set_ylabel("torque [Nm]")
    ax.legend(loc="upper right", fontsize=8)

    ax = axes[2]
    ax.plot(t, cols["delta_psi2_deg"], label="Δψ2", lw=1)
    armed = [e for e in events if e.get("event") == "detector_armed"]
    _threshold_lines(ax, armed, "threshold_deg", t[-1], "r", "threshold")
    for e in events:
        if e.get("event") == "detection":
            ax.axvline(e["t_s"], color="k", lw=0.8, alpha=0.6)
    ax.set_ylabel("Δψ2 [deg]")
    ax.legend(loc="upper left", fontsize=8)
    _sigma_statistic(ax, t, cols, armed)

    ax = axes[3]
    segs = _segments(t, cols["state"])
    names = sorted({s for s, _, _ in segs}, key=lambda n: [x for x, _, _ in segs].index(n))
    cmap = plt.get_cmap("tab20")
    for s, a, b in segs:
        k = names.index(s)
        ax.barh(0, max(b - a, 0.05), left=a, color=cmap(k % 20), edgecolor="none")
        if b - a > 0.04 * max(t[-1] - t[0], 1e-9) if t else False:
            ax.text((a + b) / 2, 0, s.replace("_", "\n", 1), ha="center", va="center", fontsize=6)
    ax.set_yticks([])
    ax.set_xlabel("time [s]")
    ax.set_ylabel("state")
    fig.tight_layout()
    out = Path(output) if output is not None else run_dir / "plot.png"
    try:
        fig.savefig(out, dpi=110)
    except OSError as exc:
        raise ConfigError(f"cannot write {out}: {exc.strerror}") from None
    finally:
        plt.close(fig)
    return out
