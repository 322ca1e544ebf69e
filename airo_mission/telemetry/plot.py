"""A run as the paper's Fig. 13: joint angles, torques, Δψ2 against its threshold, and states.

Matplotlib with the Agg backend (no display needed). The threshold comes
from the ``detector_armed`` events (it may change per attempt), detections
are marked on the Δψ2 panel, failed attempts are shaded from their arming to
their failure and named with their cause, and the bottom panel labels every
state, short ones too (staggered labels). The x axis is time or, with
``x="distance"``, odometry (chainage, as inspection reports use); then the
curves follow the robot back and forth (back-offs, the return).
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any

from airo_mission.engine.view import RunView, fold
from airo_mission.engine.view_records import Attempt
from airo_mission.errors import ConfigError
from airo_mission.telemetry.record import EventLog, read_run_events
from airo_mission.telemetry.record import read_telemetry as read_record_telemetry
from airo_mission.telemetry.run_dir import SUMMARY_FILE
from airo_mission.telemetry.run_files import read_events as read
from airo_mission.telemetry.run_files import read_json
from airo_mission.telemetry.segments import check_same_run

__all__ = ["plot_run", "plot_png", "read_telemetry", "read_events", "X_AXES", "state_segments"]

#: The x axes a plot can have: the column each uses and its label.
X_AXES = {"time": ("t_s", "time [s]"), "distance": ("odometry_m", "distance along the pipe (odometry) [m]")}


def read_telemetry(run_dir: Path, log: EventLog | None = None) -> dict[str, Any]:
    """Columns of ``telemetry.csv`` (``array('d')`` of floats, lists for ``state`` and ``mode``).

    Read by the one run reader (:func:`airo_mission.telemetry.record.read_telemetry`):
    streaming, capped to memory, a torn last line dropped, any other bad line refused,
    and rows that are not the run or segments of its events (``log``: read here when not given).
    """
    return read_record_telemetry(Path(run_dir), log=log).columns


def read_events(run_dir: Path) -> list[dict[str, Any]]:
    """The events of a run (bounded reading: :func:`airo_mission.telemetry.run_files.read_events`)."""
    return read(Path(run_dir))


def state_segments(xs: list[float], ts: list[float], states: list[str]) -> list[tuple[str, float, float, float]]:
    """(state, x at start, x at end, duration) of each run of equal states."""
    segs: list[tuple[str, float, float, float]] = []
    t0 = ts[0] if ts else 0.0
    for x, t, s in zip(xs, ts, states, strict=True):
        if segs and segs[-1][0] == s:
            segs[-1] = (s, segs[-1][1], x, t - t0)
        else:
            t0 = t
            segs.append((s, x, x, 0.0))
    return segs


def _short(state: str) -> str:
    """``step5_approach`` → ``5 approach``: room for labels."""
    if state.startswith("step"):
        return state[4:].replace("_", " ", 1)
    return state


def _armed_x(a: Attempt, xkey: str) -> float | None:
    """Where (``t_s``) or when (``distance_m``) an attempt's detector was armed; None if it was not."""
    x = a.armed_t_s if xkey == "t_s" else a.armed_m
    return x if x is not None and math.isfinite(x) else None


def _threshold_lines(ax: Any, armed: list[Attempt], key: str, x_end: float, color: str, label: str,
                     xkey: str) -> bool:
    """Each armed attempt's threshold ``key`` from its arming to the next one; False if none has it."""
    with_key = [a for a in armed if a.params.get(key) is not None]
    for i, a in enumerate(with_key):
        end = _armed_x(with_key[i + 1], xkey) if i + 1 < len(with_key) else x_end
        ax.hlines(a.params[key], _armed_x(a, xkey), end, colors=color, linestyles=":", label=label if i == 0 else None)
    return bool(with_key)


def _sigma_statistic(ax: Any, x: list[float], cols: dict[str, list[Any]], armed: list[Attempt], xkey: str) -> None:
    """A σ-scaled detector's statistic and threshold on a second axis (its units are not degrees)."""
    if "detector_statistic" not in cols or not any("threshold_sigma" in a.params for a in armed):
        return
    twin = ax.twinx()
    twin.plot(x, cols["detector_statistic"], color="tab:green", lw=0.9, label="statistic")
    _threshold_lines(twin, armed, "threshold_sigma", max(x), "tab:green", "threshold [σ]", xkey)
    detector = next(a.detector for a in armed if "threshold_sigma" in a.params)
    twin.set_ylabel(f"{detector} statistic [σ]")
    twin.legend(loc="upper right", fontsize=8)


def _failed_attempts(view: RunView, events: list[dict[str, Any]], xkey: str) -> list[tuple[float, float, str]]:
    """(x of arming, x of failure, label) of every failed attempt: the observations' rows of the run's fold."""
    from airo_mission.telemetry.observations import observation_rows

    armed: dict[tuple[int | None, int | None], float] = {
        (a.step, a.attempt): x for a in view.attempts if (x := _armed_x(a, xkey)) is not None}
    out = []
    for row in observation_rows(None, events, view=view):
        if row.kind != "failed attempt":
            continue
        x_fail = row.t_s if xkey == "t_s" else row.distance_m
        out.append((armed.get((row.step, row.attempt), x_fail), x_fail, f"attempt {row.attempt}: {row.cause}"))
    return out


def _lanes(segs: list[tuple[str, float, float, float]], gap: float) -> list[int]:
    """A lane per segment so that no two overlap in x (against distance the robot goes back and forth)."""
    taken: list[list[tuple[float, float]]] = []
    out = []
    for _s, a, b, _d in segs:
        lo, hi = min(a, b), max(a, b)
        for k, ivs in enumerate(taken):
            if all(hi + gap <= l0 or lo >= h0 + gap for l0, h0 in ivs):
                ivs.append((lo, hi))
                out.append(k)
                break
        else:
            taken.append([(lo, hi)])
            out.append(len(taken) - 1)
    return out


def _states_panel(ax: Any, x: list[float], t: list[float], states: list[str]) -> None:
    import matplotlib.pyplot as plt

    segs = state_segments(x, t, states)
    names = list(dict.fromkeys(s for s, *_ in segs))
    cmap = plt.get_cmap("tab20")
    span = (max(x) - min(x)) or 1e-9
    lanes = _lanes(segs, span * 0.001)
    stagger = 0
    for (s, a, b, _dur), lane in zip(segs, lanes, strict=True):
        lo, hi = min(a, b), max(a, b)
        y0 = -3.0 * lane
        ax.barh(y0, max(hi - lo, span * 0.002), left=lo, height=1.0, color=cmap(names.index(s) % 20),
                edgecolor="none")
        if hi - lo > 0.06 * span:
            ax.text((lo + hi) / 2, y0, _short(s), ha="center", va="center", fontsize=6)
        else:  # too short to hold its name: stagger the label above and below the bar
            stagger += 1
            up = stagger % 2 == 1
            dy = 1.0 if (stagger // 2) % 2 == 0 else 1.35
            ax.annotate(_short(s), xy=((lo + hi) / 2, y0 + (0.5 if up else -0.5)),
                        xytext=((lo + hi) / 2, y0 + (dy if up else -dy)), ha="center", va="center",
                        fontsize=5.5, arrowprops={"arrowstyle": "-", "lw": 0.4, "color": "0.4"})
    ax.set_ylim(-3.0 * max(lanes, default=0) - 1.6, 1.6)
    ax.set_yticks([])


def _plot_columns(run_dir: Path, xkey: str, log: EventLog) -> dict[str, Any]:
    """The telemetry columns of ``run_dir``, refused with a one-line ConfigError when there is nothing to plot."""
    cols = read_telemetry(run_dir, log)
    if not cols.get("t_s"):
        raise ConfigError(f"{run_dir}: telemetry has no rows to plot")
    if xkey not in cols:
        raise ConfigError(f"{run_dir}: telemetry has no {xkey} column")
    return cols


def _title(run_dir: Path, run_id: str | None) -> str:
    """``mission: result`` from the run's summary, else the directory name (a damaged summary only loses the title).

    Another run's summary is refused (:func:`check_same_run`), so a copied-over summary cannot mislabel the plot.
    """
    title = run_dir.name
    try:
        s = read_json(run_dir / SUMMARY_FILE)  # a damaged summary only loses the title
    except ConfigError:
        s = None
    if isinstance(s, dict):
        check_same_run(s, run_id, run_dir / SUMMARY_FILE)  # another run's summary: refused
        title = f"{s.get('mission', title)}: {s.get('result', '?')}"
    return title


def _angles_panel(ax: Any, x: list[float], cols: dict[str, Any], title: str) -> None:
    """First panel (as Fig. 13): θ3in, θ3 and θ3d, the last only while the joint is under angle control."""
    ax.plot(x, cols["theta3in_deg"], label="θ3in", lw=1)
    ax.plot(x, cols["theta3_deg"], label="θ3", lw=1)
    theta3d = [v if m == "ANGLE" else math.nan for v, m in zip(cols["theta3d_deg"], cols["mode"], strict=True)]
    ax.plot(x, theta3d, "--", label="θ3d (angle control)", lw=1)
    ax.set_ylabel("angle [deg]")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title)


def _torques_panel(ax: Any, x: list[float], cols: dict[str, Any]) -> None:
    """Second panel (as Fig. 13): τ3d (only under torque control), raw τ3 and the RC-filtered τ3f."""
    tau3d = [v if m == "TORQUE" else math.nan for v, m in zip(cols["tau3d_nm"], cols["mode"], strict=True)]
    ax.plot(x, tau3d, "--", label="τ3d", lw=1)
    ax.plot(x, cols["tau3_nm"], label="τ3", lw=0.6, alpha=0.7)
    ax.plot(x, cols["tau3_filtered_nm"], label="τ3f (RC filter)", lw=1.2)
    ax.set_ylabel("torque [Nm]")
    ax.legend(loc="upper right", fontsize=8)


def _delta_psi2_panel(ax: Any, x: list[float], cols: dict[str, Any], view: RunView, evkey: str) -> None:
    """Third panel (as Fig. 13): Δψ2 against each attempt's threshold, detections as vertical lines."""
    ax.plot(x, cols["delta_psi2_deg"], label="Δψ2", lw=1)
    armed = [a for a in view.attempts if _armed_x(a, evkey) is not None]
    _threshold_lines(ax, armed, "threshold_deg", max(x), "r", "threshold", evkey)
    for t_s, distance_m in (hit for a in view.attempts for hit in a.detections):
        ax.axvline(t_s if evkey == "t_s" else distance_m, color="k", lw=0.8, alpha=0.6)
    ax.set_ylabel("Δψ2 [deg]")
    ax.legend(loc="upper left", fontsize=8)
    _sigma_statistic(ax, x, cols, armed, evkey)


def _shade_failed_attempts(axes: Any, view: RunView, events: list[dict[str, Any]], evkey: str) -> None:
    """Shade each failed attempt from its arming to its failure on the three curve panels and name its cause."""
    for i, (x0, x1, label) in enumerate(_failed_attempts(view, events, evkey)):
        for a in axes[:3]:
            a.axvspan(min(x0, x1), max(x0, x1) or x1, color="tab:red", alpha=0.10, lw=0)
            a.axvline(x1, color="tab:red", lw=1.0, ls="--")
        axes[0].annotate(f"✗ {label}", xy=(x1, 1.0 - 0.09 * (i % 4)), xycoords=("data", "axes fraction"),
                         fontsize=7, color="tab:red", ha="left", va="top")


def plot_figure(run_dir: Path, x_axis: str = "time") -> Any:
    """The figure of a run (caller closes it); ConfigError for an unreadable run directory."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if x_axis not in X_AXES:
        raise ConfigError(f"--x {x_axis}: not one of {', '.join(X_AXES)}")
    xkey, xlabel = X_AXES[x_axis]
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir}: not a run directory")
    log, identity = read_run_events(run_dir)
    cols = _plot_columns(run_dir, xkey, log)
    events = log.events
    evkey = "t_s" if xkey == "t_s" else "distance_m"
    events = [e for e in events if isinstance(e.get(evkey), int | float)]
    x, t = cols[xkey], cols["t_s"]
    title = _title(run_dir, identity.run_id)

    fig, axes = plt.subplots(4, 1, figsize=(10, 9.5), sharex=True, height_ratios=[3, 3, 3, 1.8])
    _angles_panel(axes[0], x, cols, title)
    _torques_panel(axes[1], x, cols)
    view = fold(events)  # the run's one fold (engine/view.py): thresholds, detections, failed attempts
    _delta_psi2_panel(axes[2], x, cols, view, evkey)
    _shade_failed_attempts(axes, view, events, evkey)
    _states_panel(axes[3], x, t, cols["state"])
    axes[3].set_xlabel(xlabel)
    axes[3].set_ylabel("state")
    fig.tight_layout()
    return fig


def plot_png(run_dir: Path, x_axis: str = "time", dpi: int = 110) -> bytes:
    """The plot of a run as PNG bytes."""
    import matplotlib.pyplot as plt

    fig = plot_figure(run_dir, x_axis)
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    finally:
        plt.close(fig)
    return buf.getvalue()


def plot_run(run_dir: Path, output: Path | None = None, x_axis: str = "time") -> Path:
    """Write the PNG (default ``RUN_DIR/plot.png``) atomically and return its path.

    ``output`` must be a ``.png`` file name (or a device such as ``/dev/null``);
    a directory or another extension is refused before plotting.
    """
    from airo_mission.output_files import check_output, write_atomic

    out = check_output(Path(output), (".png",)) if output is not None else Path(run_dir) / "plot.png"
    return write_atomic(out, plot_png(run_dir, x_axis))
