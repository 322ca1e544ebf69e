"""The observations table of a run: everything that happened, at its distance along the pipe.

In-pipe inspection is reported against chainage, so this module renders a
run's one fold (RunView's timeline, engine/view_records.py: it folds no
event itself) and the mission's pipe network into rows: each pipe feature
passed (a bend; a tee where its trigger fired, beside the pipe file's
position, with the exit taken and the attempts), each inspection stop with
its code and note, each failed attempt with its cause in words, each fault
and stop (engine/view.py's one set), each operator command and note, the
start, resumes and the end. ``distance_m`` is odometry as the events record
it (never the simulator's ground truth). :func:`observation_rows` is the pure
core; :func:`airo_mission.report.inputs.write_observations` writes
``observations.csv`` and ``.json`` (each atomically). Causes:
:func:`failure_cause`, ``docs/report.md``.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from airo_mission.engine.view import Incident, Inspection, RunView, fold
from airo_mission.engine.view_records import (
    Captured,
    Command,
    ControlChange,
    End,
    Exhausted,
    Failure,
    Passage,
    Resume,
    Started,
)
from airo_mission.escaping import csv_cell
from airo_mission.mission.model import Mission, TBranchParams, step_kind, step_params
from airo_mission.mission.pipe import PipeBend, PipeNetwork, feature_label
from airo_mission.telemetry.causes import AT_JUNCTION, CAUSES, FeatureSpan, failure_cause, lay_out

__all__ = [
    "Observation", "FeatureSpan", "CAUSES", "AT_JUNCTION", "COLUMNS", "lay_out", "failure_cause",
    "observation_rows", "save_observations", "rows_to_csv", "rows_to_json", "OBSERVATIONS_CSV",
    "OBSERVATIONS_JSON",
]

OBSERVATIONS_CSV = "observations.csv"
OBSERVATIONS_JSON = "observations.json"

#: The CSV columns, in order (also the keys of each JSON row). ``map_distance_m``: where the pipe
#: file puts the feature (a tee's edge, a bend's start) beside ``distance_m``, where the robot met it
#: (a tee: the trigger's chainage); ``code`` and ``note``: an inspection stop's observation code and
#: note, or an operator's note.
COLUMNS = ("t_s", "distance_m", "kind", "label", "step", "attempt", "cause", "detail", "map_distance_m", "code",
           "note")

@dataclass(frozen=True, slots=True)
class Observation:
    """One row of the table. ``cause`` is set on failed attempts only."""

    t_s: float
    distance_m: float
    kind: str
    label: str
    step: int | None = None
    attempt: int | None = None
    cause: str = ""
    detail: str = ""
    map_distance_m: float | None = None
    code: str = ""
    note: str = ""

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _num(v: Any) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return math.nan
    return f


def _crossing(track: Sequence[tuple[float, float]], at_m: float) -> tuple[float, float] | None:
    """(t, distance) where the track first reaches ``at_m`` going forward, interpolated; None if never."""
    for (t0, d0), (t1, d1) in zip(track, track[1:], strict=False):
        if d0 < at_m <= d1:
            f = (at_m - d0) / (d1 - d0)
            return t0 + f * (t1 - t0), at_m
    if track and track[0][1] >= at_m and at_m <= 0.0:
        return track[0]
    return None


def _fmt_m(v: float) -> str:
    return f"{v:.2f} m"


def _m(v: float | None) -> str:
    return "" if v is None or not math.isfinite(v) else f"{v:.3f}"


class _Route:
    """What the mission and its pipe say about each step: its kind, its tee, the exit it takes, inspect labels."""

    def __init__(self, mission: Mission | None, pipe: PipeNetwork | None) -> None:
        self.spans = lay_out(pipe) if pipe is not None else []
        self.diameter_m = pipe.inner_diameter_m if pipe is not None else 0.104
        tees = [s for s in self.spans if s.kind == "tee"]
        self.step_kinds: dict[int, str] = {}
        self.step_tee: dict[int, FeatureSpan] = {}
        self.step_exit: dict[int, str] = {}
        self.step_params: dict[int, Any] = {}
        k = 0
        for i, step in enumerate(mission.steps if mission is not None else []):
            kind = step_kind(step)
            self.step_kinds[i] = kind
            self.step_params[i] = params = step_params(step)
            if kind == "tbranch":
                if isinstance(params, TBranchParams):
                    self.step_exit[i] = params.exit
                if k < len(tees):
                    self.step_tee[i] = tees[k]
                k += 1
        self.inspect_steps = [i for i, k in self.step_kinds.items() if k == "inspect"]

    def inspect_step(self, label: str) -> int | None:
        """The first inspect step not yet met whose label this is (each is met once)."""
        at = next((i for i in self.inspect_steps if str(getattr(self.step_params.get(i), "label", "")) == label), None)
        if at is not None:
            self.inspect_steps.remove(at)
        return at

    def is_tbranch(self, step: int) -> bool:
        return self.step_kinds.get(step, "tbranch") == "tbranch"


class _Renderer:
    """The rows of the run's records (RunView's timeline, engine/view_records.py), one method per record type."""

    def __init__(self, route: _Route) -> None:
        self.route = route
        self.rows: list[Observation] = []
        self.tee_rows: set[int] = set()

    def record(self, rec: Any) -> None:
        render = _RENDER.get(type(rec))
        if render is not None:
            self.rows.append(render(self, rec))

    def started(self, r: Started) -> Observation:
        return Observation(r.t_s, r.distance_m, "start", "run started", detail=f"mission {r.mission}, seed {r.seed}")

    def resume(self, r: Resume) -> Observation:
        """A new segment, in time order (the earlier segment's end is a ``segment end``: :meth:`end`)."""
        return Observation(r.t_s, r.distance_m, "resume", "run resumed", step=r.step, attempt=r.attempt,
                           detail=f"from checkpoint {r.checkpoint}; the robot at {_fmt_m(r.distance_m)}")

    def end(self, r: End) -> Observation:
        return Observation(r.t_s, r.distance_m, "segment end" if r.segment_end else "end", f"run {r.state}",
                           detail=r.reason)

    def inspection(self, r: Inspection) -> Observation:
        return Observation(r.t_s, r.distance_m, "inspection", r.label, step=self.route.inspect_step(r.label),
                           detail=f"stop of {r.dwell_s:g} s", code=r.code, note=r.note)

    def incident(self, r: Incident) -> Observation:
        """A fault (kind ``fault``) or a stop that is not a normal end (kind ``stop``), in the words of RunView."""
        return Observation(r.t_s, r.distance_m, "fault" if r.is_fault else "stop",
                           f"{r.event}: {r.kind}" if r.kind else r.event, step=r.step, detail=r.text)

    def capture(self, r: Captured) -> Observation:
        files = ", ".join(r.files)
        if not r.ok:  # a failed capture is recorded with its reason (the mission went on)
            files = f"{r.capture} failed: {r.message}" + (f"; {files}" if files else "")
        return Observation(r.t_s, r.distance_m, "capture", r.label, step=r.step, detail=files)

    def command(self, r: Command) -> Observation:
        detail = f"from {r.source}, " + ("accepted" if r.accepted else f"refused: {r.reason or 'no reason given'}")
        detail = f"{r.text} ({detail})" if r.text else detail
        return Observation(r.t_s, r.distance_m, "operator", r.command, step=r.step, detail=detail, note=r.text)

    def control(self, r: ControlChange) -> Observation:
        """A hand-over of the control lock (issue 27 item 4): who holds it now, from whom, how."""
        return Observation(r.t_s, r.distance_m, "operator", f"control: {r.holder or 'nobody'}", step=r.step,
                           detail=f"{r.by or 'changed'}; held before by {r.previous or 'nobody'}")

    def failure(self, r: Failure) -> Observation:
        """A failed attempt (a T-branch) or step, with its cause in words and what followed (retry, exhaustion)."""
        route = self.route
        if not r.recorded:  # a retry without its failure event (an operator's retry, say)
            cause = "operator" if r.operator else "unknown"
            kind, label, detail = "failed attempt", f"attempt {r.attempt} failed: {cause}", r.reason
        else:
            tee = route.step_tee.get(r.step)
            cause = "operator" if r.operator else failure_cause(r.name, r.trigger_m, tee, route.diameter_m,
                                                                r.distance_m)
            where = f"triggered at {_fmt_m(r.trigger_m)}" if r.trigger_m is not None else "no trigger"
            if tee is not None:
                where += f", tee edge at {_fmt_m(tee.start_m)} by the pipe file"
            if route.is_tbranch(r.step):
                kind, label = "failed attempt", f"attempt {r.attempt} failed: {cause}"
            else:
                kind, label, where = "step failed", f"step {r.step} failed: {cause}", f"step {r.step}"
            detail = f"{r.name}: {r.reason} ({where})"
        if r.retry is not None:
            detail += f"; retry {r.retry.next_attempt} after backing off {r.retry.backoff_m:g} m"
        if r.exhausted:
            detail += "; retries exhausted, step aborted"
        return Observation(r.t_s, r.distance_m, kind, label, r.step, r.attempt, cause, detail)

    def passage(self, r: Passage) -> Observation:
        """A tee a T-branch step settled past: where it was triggered (the trigger's chainage), the exit taken."""
        tee = self.route.step_tee.get(r.step)
        at, t_at = (r.trigger_m, r.trigger_t_s) if r.trigger_m is not None and r.trigger_t_s is not None else (
            r.distance_m, r.t_s)
        detail = (f"detected at {_fmt_m(at)}" if r.trigger_m is not None else "no trigger recorded") + \
            f", settled at {_fmt_m(r.distance_m)}"
        if tee is not None:
            self.tee_rows.add(tee.index)
            p = tee.params
            detail = (f"entered from the {p.entry} line, left by the {p.exit}; " + detail
                      + f"; at {_fmt_m(tee.start_m)} by the pipe file")
        label = _named(f"tee, exit {self.route.step_exit.get(r.step, '?')} taken", tee)
        return Observation(t_at, at, "tee", label, r.step, r.attempts, "", f"{r.attempts} attempt(s); {detail}",
                           tee.start_m if tee is not None else None)

    def exhausted(self, r: Exhausted) -> Observation | None:
        """A T-branch step that ran out of attempts: its tee is in the table too, as not passed."""
        if not self.route.is_tbranch(r.step):
            return None
        tee = self.route.step_tee.get(r.step)
        detail = f"{r.attempts} attempt(s), retries exhausted"
        if tee is not None:
            self.tee_rows.add(tee.index)
            detail += f"; entered from the {tee.params.entry} line; at {_fmt_m(tee.start_m)} by the pipe file"
        label = _named(f"tee, exit {self.route.step_exit.get(r.step, '?')} not taken", tee)
        return Observation(r.t_s, r.distance_m, "tee", label, r.step, r.attempts, "", detail,
                           tee.start_m if tee is not None else None)

    def features(self, track: Sequence[tuple[float, float]]) -> None:
        """Bends (and tees no T-branch step went through) where odometry first reaches them."""
        for span in self.route.spans:
            if span.kind == "straight" or span.index in self.tee_rows:
                continue
            hit = _crossing(track, span.start_m)
            if hit is None:
                continue
            p = span.params
            if isinstance(p, PipeBend):
                label = f"bend {p.angle_deg:g}° in plane {p.plane_deg:g}°"
                detail = f"radius {p.radius_m:g} m, {span.length_m:.2f} m of arc, pipe segment {span.index}"
            else:
                label = f"tee, {p.exit} line ahead"
                detail = f"entered from the {p.entry} line; pipe segment {span.index}"
            self.rows.append(Observation(hit[0], hit[1], span.kind, _named(label, span), detail=detail,
                                         map_distance_m=span.start_m))


def _named(label: str, span: FeatureSpan | None) -> str:
    """The label with the pipe file's id and name of the feature, when it gives them (``tee ... (T3 ...)``)."""
    name = feature_label(span.params) if span is not None else ""
    return f"{label} ({name})" if name else label


_RENDER: dict[type, Any] = {
    Started: _Renderer.started,
    Resume: _Renderer.resume,
    End: _Renderer.end,
    Inspection: _Renderer.inspection,
    Incident: _Renderer.incident,
    Captured: _Renderer.capture,
    Command: _Renderer.command,
    ControlChange: _Renderer.control,
    Failure: _Renderer.failure,
    Passage: _Renderer.passage,
    Exhausted: _Renderer.exhausted,
}


def observation_rows(
    mission: Any,
    events: Iterable[dict[str, Any]],
    pipe: PipeNetwork | None = None,
    track: Sequence[tuple[float, float]] | None = None,
    *,
    view: RunView | None = None,
) -> list[Observation]:
    """The observations of a run, in time order (a pure function of its arguments).

    ``mission`` is a :class:`Mission` or a ``LoadedMission`` (whose pipe is used
    when ``pipe`` is None); ``track`` the (t_s, odometry_m) of every telemetry
    row, which places the bends exactly (without it, the events' own positions).
    The rows render the run's one fold (``view``: RunView, engine/view.py;
    folded here from ``events`` when not given).
    """
    if pipe is None:
        pipe = getattr(mission, "pipe", None)
    model = getattr(mission, "mission", mission)
    events = [e for e in events if isinstance(e, dict)]
    if view is None:
        view = fold(events)
    render = _Renderer(_Route(model if isinstance(model, Mission) else None,
                              pipe if isinstance(pipe, PipeNetwork) else None))
    for rec in view.timeline:
        render.record(rec)
    if not track:
        track = [(t, d) for t, d in ((_num(e.get("t_s")), _num(e.get("distance_m"))) for e in events)
                 if math.isfinite(t) and math.isfinite(d)]
    render.features(track)
    order = {"start": 0, "end": 2}
    return sorted(render.rows, key=lambda r: (order.get(r.kind, 1), r.t_s if math.isfinite(r.t_s) else 0.0))


def rows_to_csv(rows: Sequence[Observation]) -> str:
    """The table as CSV text (millimetre distances, centisecond times); text cells neutralised for spreadsheets.

    Labels, notes and codes come from mission files and people: a cell that
    would start a formula (``= + - @``, a tab) is written with a leading
    ``'`` (:func:`airo_mission.escaping.csv_cell`).
    """
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow([f"{r.t_s:.2f}", f"{r.distance_m:.3f}", *(csv_cell(x) for x in (r.kind, r.label)),
                    "" if r.step is None else r.step, "" if r.attempt is None else r.attempt,
                    *(csv_cell(x) for x in (r.cause, r.detail)), _m(r.map_distance_m),
                    *(csv_cell(x) for x in (r.code, r.note))])
    return buf.getvalue()


def _json_row(r: Observation) -> dict[str, Any]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r.as_dict().items()}


def rows_to_json(mission_name: str, rows: Sequence[Observation]) -> str:
    """The table as one JSON document (no NaN: an unknown number is null)."""
    data = {"mission": mission_name, "columns": list(COLUMNS), "rows": [_json_row(r) for r in rows]}
    return json.dumps(data, indent=1, allow_nan=False) + "\n"


def save_observations(run_dir: Path, mission_name: str, rows: Sequence[Observation], *, durable: bool = True) -> None:
    """Write ``rows`` as ``observations.csv`` and ``observations.json`` into ``run_dir`` (each atomically).

    For the engine at the end of a run: ``save_observations(run_dir, name,
    observation_rows(loaded, events))``. ConfigError (one line) on an OS error.
    """
    from airo_mission.output_files import write_atomic  # the one atomic writer

    write_atomic(Path(run_dir) / OBSERVATIONS_CSV, rows_to_csv(rows), durable=durable)
    write_atomic(Path(run_dir) / OBSERVATIONS_JSON, rows_to_json(mission_name, rows), durable=durable)
