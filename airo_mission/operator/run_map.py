"""Where the run is on the pipe map, as an operator steers by it: chainage, next feature, end of step, inspect stop.

:class:`RunMap` is an observer of the run's events (cheap: a few events per
step, nothing per tick); :meth:`RunMap.view` turns the newest telemetry row
into what the terminal live view and the web console show:

- **chainage**: distance along the pipe from its entry, from the engine's
  odometry and the entry odometry the run recorded (``mission_started`` /
  ``resumed``), plus the pipe file's datum when it has one;
- **next feature**: the next bend or tee of the pipe file ahead of the head,
  and how far it is ("next: segment 1 tee (entry branch → exit main) in 0.42 m");
- **end of step**: where the current step ends (a straight's distance from
  where it began; a T-branch at its tee; an inspect stop where it is);
- **inspect stop**: label, code, note and the dwell left (holds do not count,
  as in the engine's inspect step).

Everything comes from events and rows (what the engine decided from sensor
frames), never from the simulator's ground truth. :func:`event_text` gives
each event with its detail, for both views' event logs.
"""

from __future__ import annotations

import math
from typing import Any

from airo_mission.engine.view import RunView
from airo_mission.mission.feasibility import Feature, pipe_features
from airo_mission.mission.loader import LoadedMission
from airo_mission.mission.model import step_kind, step_params
from airo_mission.mission.pipe import PipeTee
from airo_mission.printable import printable

__all__ = ["RunMap", "EventLog", "event_text", "datum_offset_m", "backend_mark", "session_mark"]

#: events too frequent or too internal for an operator's event log
QUIET_EVENTS = frozenset({"transition", "checkpoint", "phase_ended", "attempt_ended"})


def backend_mark(label: str, simulated_time: bool) -> str:
    """SIM, EMULATED or ROBOT: what the operator is driving (the live view's and the console's title)."""
    if simulated_time or label in ("sim", "replay"):
        return "SIM"
    if label.endswith("-emulated"):
        return "EMULATED"
    return "ROBOT"


def session_mark(session: Any) -> str:
    """The backend mark of a session (its record's label and its backend's clock)."""
    backend = getattr(session, "backend", None)
    return backend_mark(str(getattr(session, "backend_label", "") or ""), bool(getattr(backend, "simulated_time", True)))


class EventLog:
    """An observer keeping the last events as text with their detail (the terminal view's events box)."""

    def __init__(self, size: int = 8) -> None:
        from collections import deque

        self.lines: deque[str] = deque(maxlen=size)

    def event(self, e: dict[str, Any]) -> None:
        if e.get("event") not in QUIET_EVENTS:
            self.lines.append(event_text(e))


def datum_offset_m(pipe: Any) -> tuple[float, str]:
    """(chainage at the entry [m], what the datum is) from the pipe file's ``datum`` if it has one, else (0, "")."""
    datum = getattr(pipe, "datum", None) if pipe is not None else None
    if datum is None:
        return 0.0, ""
    if isinstance(datum, int | float):
        return float(datum), f"{float(datum):g} m at the entry"
    offset = 0.0
    for key in ("chainage_m", "entry_chainage_m", "chainage_at_entry_m", "offset_m"):
        value = getattr(datum, key, None)
        if isinstance(value, int | float) and math.isfinite(value):
            offset = float(value)
            break
    label = getattr(datum, "label", None) or getattr(datum, "name", None) or getattr(datum, "description", None)
    text = f"{offset:g} m at the entry" + (f" ({label})" if label else "")
    return offset, printable(text)


def _feature_name(f: Feature) -> str:
    label = getattr(f.params, "label", None) or getattr(f.params, "name", None)
    if isinstance(f.params, PipeTee):
        what = f"tee (entry {f.params.entry} → exit {f.params.exit})"
    else:
        what = f"{f.kind} ({getattr(f.params, 'angle_deg', 0):g}°)" if f.kind == "bend" else f.kind
    return printable(f"{label} {what}" if label else f"segment {f.index} {what}")


class RunMap:
    """The run's fold in; :meth:`view` of the newest row out (chainage, next feature, end of step, inspect stop).

    What it knows of the run (the entry odometry, the step and where it began,
    the inspect stop and its holds) is the run's one fold (RunView,
    engine/view.py): ``view`` shares a view another observer feeds (the
    console's, the terminal snapshot's); without one, :meth:`event` feeds its own.
    """

    def __init__(self, loaded: LoadedMission, backend_mark: str = "", view: RunView | None = None) -> None:
        self.backend_mark = backend_mark
        self.features = pipe_features(loaded.pipe) if loaded.pipe is not None else []
        self.datum_m, self.datum_text = datum_offset_m(loaded.pipe)
        self.steps = [(step_kind(s), step_params(s)) for s in loaded.mission.steps]
        self._feeds = view is None
        self.run = view if view is not None else RunView([k for k, _ in self.steps], live=True)

    # ------------------------------------------------------------- events
    def event(self, e: dict[str, Any]) -> None:
        """Feed the fold (a no-op when it is shared: its owner feeds it)."""
        if self._feeds:
            self.run.event(e)

    @property
    def entry_odometry_m(self) -> float | None:
        return self.run.entry_m

    @property
    def step(self) -> int | None:
        return self.run.entered_step

    @property
    def step_start_m(self) -> float | None:
        """The odometry where the current step began."""
        return self.run.step_start_m

    @property
    def held_since_s(self) -> float | None:
        return self.run.held_since_s

    # ------------------------------------------------------------- the view
    def chainage_m(self, odometry_m: float) -> float | None:
        if self.entry_odometry_m is None or not math.isfinite(odometry_m):
            return None
        return self.datum_m + odometry_m - self.entry_odometry_m

    def view(self, row: Any) -> dict[str, Any]:
        """The map part of a view (JSON-ready; None where unknown)."""
        odometry = float(row.odometry_m) if row is not None else math.nan
        from_entry = None if self.entry_odometry_m is None or not math.isfinite(odometry) else (
            odometry - self.entry_odometry_m)
        out: dict[str, Any] = {
            "backend": self.backend_mark,
            "odometry_m": odometry if math.isfinite(odometry) else None,
            "chainage_m": None if from_entry is None else self.datum_m + from_entry,
            "datum": self.datum_text,
            "next_feature": None,
            "step_end": None,
            "inspect": None,
        }
        if from_entry is None:
            return out
        nxt = next((f for f in self.features if f.kind != "straight" and f.end_m > from_entry + 1e-6), None)
        if nxt is not None:
            ahead = max(0.0, nxt.start_m - from_entry)
            out["next_feature"] = {"name": _feature_name(nxt), "distance_m": ahead,
                                   "chainage_m": self.datum_m + nxt.start_m,
                                   "text": f"next: {_feature_name(nxt)} " +
                                           ("here" if ahead <= 0 else f"in {ahead:.2f} m")}
        out["step_end"] = self._step_end(odometry)
        out["inspect"] = self._inspect(row)
        return out

    def _step_end(self, odometry_m: float) -> dict[str, Any] | None:
        if self.step is None or not 0 <= self.step < len(self.steps):
            return None
        kind, params = self.steps[self.step]
        distance = getattr(params, "distance_m", None)
        if kind == "straight" and isinstance(distance, int | float) and self.step_start_m is not None:
            left = self.step_start_m + distance - odometry_m
            end = self.chainage_m(self.step_start_m + distance)
            return {"distance_m": left, "chainage_m": end, "text": f"step ends in {max(0.0, left):.2f} m"
                    + (f" (chainage {end:.2f} m)" if end is not None else "")}
        if kind == "tbranch":
            return {"distance_m": None, "chainage_m": None, "text": "step ends past the tee (after the settle)"}
        if kind == "inspect":
            return {"distance_m": 0.0, "chainage_m": None, "text": "step ends when the dwell is over"}
        return {"distance_m": None, "chainage_m": None, "text": f"{kind}: ends when the engine says so"}

    def _inspect(self, row: Any) -> dict[str, Any] | None:
        """The inspect stop under way: label, code, note and the dwell left (holds do not count)."""
        i = self.run.inspecting
        if i is None or row is None:
            return None
        dwell_s = i.dwell_s if math.isfinite(i.dwell_s) else 0.0
        start_s = i.t_s if math.isfinite(i.t_s) else 0.0
        now = self.held_since_s if self.held_since_s is not None else float(row.t_s)
        left = max(0.0, dwell_s - (now - start_s - self.run.inspect_held_s))
        return {"label": printable(i.label), "code": printable(i.code), "note": printable(i.note), "dwell_s": dwell_s,
                "remaining_s": left, "held": self.held_since_s is not None}


def _num(value: Any) -> float | None:
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else None


#: the detail each event is shown with (its fields, in order); others show every field but the base ones
_DETAIL: dict[str, tuple[str, ...]] = {
    "run_started": ("mission", "backend", "seed"),
    "resumed": ("checkpoint", "step", "attempt", "reason"),
    "step_entered": ("step", "kind", "attempt"),
    "step_ended": ("step", "kind", "result", "reason"),
    "phase_entered": ("phase",),
    "detection": ("detector", "statistic", "delta_psi2_deg"),
    "detector_armed": ("detector", "params"),
    "operator_command": ("command", "args", "source", "accepted", "reason"),
    "hold_started": ("reason",),
    "hold_ended": ("held_s",),
    "inspection_started": ("label", "code", "dwell_s"),
    "retry": ("failed_attempt", "reason"),
    "fault": ("kind", "reason"),
    "interrupted": ("kind", "reason"),
    "run_ended": ("result", "reason"),
    "control_changed": ("holder", "previous", "by"),
}
_BASE = frozenset({"event", "t_s", "distance_m"})


def _value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.3g}"
    if isinstance(v, dict):
        return ",".join(f"{k}={_value(x)}" for k, x in v.items()) or "{}"
    return str(v)


def event_text(e: dict[str, Any], width: int = 160) -> str:
    """``  12.35 s   0.402 m  detection  moving_average statistic=1.02 …``: an event with its detail, escaped."""
    name = str(e.get("event", "?"))
    keys = _DETAIL.get(name) or tuple(k for k in e if k not in _BASE)
    detail = " ".join(f"{k}={_value(e[k])}" for k in keys if k in e and e[k] not in (None, "", {}))
    t, d = _num(e.get("t_s")), _num(e.get("distance_m"))
    where = (f"{t:8.2f} s" if t is not None else " " * 10) + (f" {d:7.3f} m" if d is not None else "")
    return printable(f"{where}  {name}  {detail}")[:width]
