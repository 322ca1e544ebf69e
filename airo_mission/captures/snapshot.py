"""``snapshot``: the robot's sensor state at the stop, and a Fig. 13-style plot of the seconds before it."""

from __future__ import annotations

import json
import math
import os
from typing import ClassVar

from pydantic import Field

from airo_mission.captures import (
    Capture,
    CaptureParams,
    CaptureRequest,
    CaptureResult,
    capture_stem,
)

__all__ = ["SnapshotCapture"]


class SnapshotParams(CaptureParams):
    seconds: float = Field(10.0, gt=0, le=120, description="how many seconds before the stop the plot shows")


class SnapshotCapture(Capture):
    """Writes ``<stem>.json`` (the newest telemetry row: what the engine saw) and ``<stem>.png``."""

    Params: ClassVar[type[SnapshotParams]] = SnapshotParams
    name: ClassVar[str] = "snapshot"

    def capture(self, request: CaptureRequest) -> CaptureResult:
        if request.run_dir is None:
            return CaptureResult(True, (), "no run directory: nothing stored")
        rows = list(request.recent_rows())
        stem = capture_stem(request)
        state = {"label": request.label, "step": request.step, "t_s": request.t_s,
                 "distance_m": request.distance_m, "code": request.code, "note": request.note,
                 "sensors": ({k: (v if not isinstance(v, float) or math.isfinite(v) else None)
                              for k, v in rows[-1]._asdict().items()} if rows else None)}
        _write_atomic(stem.with_suffix(".json"), json.dumps(state, indent=2, allow_nan=False) + "\n")
        files = [stem.with_suffix(".json")]
        seconds = getattr(self.params, "seconds", 10.0)
        recent = [r for r in rows if r.t_s >= request.t_s - seconds]
        if recent:
            files.append(_plot(recent, stem.with_suffix(".png"), request.label))
        return CaptureResult(True, tuple(str(f.relative_to(request.run_dir)) for f in files))


def _write_atomic(path: os.PathLike[str] | str, text: str) -> None:
    tmp = f"{path}.tmp"
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except OSError:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _plot(rows: list, path, label: str):  # type: ignore[no-untyped-def]
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4.5), dpi=100)
    FigureCanvasAgg(fig)
    t = [r.t_s for r in rows]
    top, bottom = fig.subplots(2, 1, sharex=True)
    top.plot(t, [r.psi1_deg for r in rows], label="ψ1")
    top.plot(t, [r.psi2_deg for r in rows], label="ψ2")
    top.set_ylabel("pots [deg]")
    top.legend(loc="best")
    bottom.plot(t, [r.tau3_nm for r in rows], label="τ3", color="tab:red")
    bottom.plot(t, [r.tau3_filtered_nm for r in rows], label="τ3 (RC)", color="tab:purple")
    bottom.set_ylabel("torque [Nm]")
    bottom.set_xlabel("t [s]")
    bottom.legend(loc="best")
    fig.suptitle(f"inspection stop: {label}")
    tmp = f"{path}.tmp.png"
    fig.savefig(tmp)
    os.replace(tmp, path)
    return path
