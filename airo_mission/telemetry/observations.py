"""The observations table of a run: everything that happened, at its distance along the pipe.

In-pipe inspection is reported against chainage, so this module folds a
run's events and the mission's pipe network into rows: each pipe feature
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

from airo_mission.engine.view import FAULT_EVENTS, STOP_EVENTS, describe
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

_OPERATOR_COMMANDS_THAT_FAIL = {"retry", "skip", "abort"}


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


def _int(v: Any) -> int | None:
    return v if isinstance(v, int) and not isinstance(v, bool) else None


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


class _Fold:
    """The state of the fold over the events; rows are appended as events arrive."""

    def __init__(self, mission: Mission | None, pipe: PipeNetwork | None) -> None:
        self.rows: list[Observation] = []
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
        self.detection: dict[int, float] = {}  # step -> distance of the current attempt's trigger
        self.detection_t: dict[int, float] = {}
        self.inspect_steps = [i for i, k in self.step_kinds.items() if k == "inspect"]
        self.attempts: dict[int, int] = {}
        self.failed: dict[tuple[int, int], Observation] = {}  # (step, attempt) -> failure row
        self.pending_operator: dict[int, str] = {}  # step -> accepted command that fails an attempt
        self.tee_rows: set[int] = set()

    def add(self, e: dict[str, Any], t: float, d: float, kind: str, label: str, **kw: Any) -> None:
        self.rows.append(Observation(t, d, kind, label, **kw))

    def event(self, e: dict[str, Any]) -> None:
        name = str(e.get("event", ""))
        t, d = _num(e.get("t_s")), _num(e.get("distance_m"))
        handler = _HANDLERS.get(name)
        if handler is not None:
            handler(self, e, t, d, _int(e.get("step")))
        elif name in FAULT_EVENTS or name in STOP_EVENTS:
            self.incident(e, name, t, d)
        elif _int(e.get("step")) is not None and "reason" in e and "state" in e:
            self.failure(e, name, t, d, e["step"])

    # ------------------------------------------------------------- one handler per event name
    def run_started(self, e: dict[str, Any], t: float, d: float, step: int | None) -> None:
        self.add(e, t, d, "start", "run started", detail=f"mission {e.get('mission', '?')}, seed {e.get('seed')}")

    def resumed(self, e: dict[str, Any], t: float, d: float, step: int | None) -> None:
        """A new segment: the earlier segment's end is not the run's end; the resume is in time order."""
        for i, row in enumerate(self.rows):
            if row.kind == "end":
                self.rows[i] = Observation(**{**row.as_dict(), "kind": "segment end"})
        self.add(e, t, d, "resume", "run resumed", step=step, attempt=_int(e.get("attempt")),
                 detail=f"from checkpoint {e.get('checkpoint')}; the robot at {_fmt_m(d)}")

    def inspection(self, e: dict[str, Any], t: float, d: float, step: int | None) -> None:
        label = str(e.get("label", ""))
        at = next((i for i in self.inspect_steps if self._inspect_label(i) == label), None)
        if at is not None:
            self.inspect_steps.remove(at)
        self.add(e, t, d, "inspection", label, step=at, detail=f"stop of {_num(e.get('dwell_s')):g} s",
                 code=str(e.get("code") or ""), note=str(e.get("note") or ""))

    def armed(self, e: dict[str, Any], t: float, d: float, step: int | None) -> None:
        if step is not None:
            self.detection.pop(step, None)
            self.detection_t.pop(step, None)
            self.attempts[step] = int(e.get("attempt") or 1)

    def detected(self, e: dict[str, Any], t: float, d: float, step: int | None) -> None:
        if step is not None:
            self.detection[step], self.detection_t[step] = d, t

    def phase_ended(self, e: dict[str, Any], t: float, d: float, step: int | None) -> None:
        """A tee passed straight has no detection event: its trigger is the approach's end (past the edge)."""
        if step is not None and e.get("phase") == "approach" and e.get("trigger") == "junction_detected":
            self.detection.setdefault(step, d)
            self.detection_t.setdefault(step, t)

    def exhausted(self, e: dict[str, Any], t: float, d: float, step: int | None) -> None:
        if step is None:
            return
        row = self.failed.get((step, int(e.get("attempts") or 0)))
        if row is not None:
            self.replace(row, detail=f"{row.detail}; retries exhausted, step aborted")
        self.tee_not_passed(e, step, t, d)

    def incident(self, e: dict[str, Any], name: str, t: float, d: float) -> None:
        """A fault (kind ``fault``) or a stop that is not a normal end (kind ``stop``), in the words of RunView."""
        kind = "fault" if name in FAULT_EVENTS else "stop"
        what = e.get("kind") or e.get("error") or ""
        self.add(e, t, d, kind, f"{name}: {what}" if what else name, step=_int(e.get("step")),
                 detail=describe(e))

    def capture(self, e: dict[str, Any], t: float, d: float, step: int | None) -> None:
        files = ", ".join(str(f) for f in e.get("files") or [])
        if e.get("ok") is False:  # a failed capture is recorded with its reason (the mission went on)
            files = f"{e.get('capture', 'capture')} failed: {e.get('message', '')}" + (f"; {files}" if files else "")
        self.add(e, t, d, "capture", str(e.get("label", "capture")), step=step, detail=files)

    def _inspect_label(self, index: int) -> str:
        return str(getattr(self.step_params.get(index), "label", ""))

    def operator(self, e: dict[str, Any], t: float, d: float, step: int | None) -> None:
        cmd = str(e.get("command", "?"))
        accepted = bool(e.get("accepted"))
        source = e.get("source") or "operator"
        detail = f"from {source}, " + ("accepted" if accepted else f"refused: {e.get('reason') or 'no reason given'}")
        args = e.get("args")
        note = str(args["text"]) if cmd == "note" and isinstance(args, dict) and args.get("text") else ""
        detail = f"{note} ({detail})" if note else detail
        self.add(e, t, d, "operator", cmd, step=step, detail=detail, note=note)
        if accepted and cmd in _OPERATOR_COMMANDS_THAT_FAIL:
            for s in ([step] if step is not None else list(self.attempts)):
                self.pending_operator[s] = cmd

    def control(self, e: dict[str, Any], t: float, d: float, step: int | None) -> None:
        """A hand-over of the control lock (issue 27 item 4): who holds it now, from whom, how."""
        holder = str(e.get("holder") or "") or "nobody"
        previous = str(e.get("previous") or "") or "nobody"
        self.add(e, t, d, "operator", f"control: {holder}", step=step,
                 detail=f"{e.get('by') or 'changed'}; held before by {previous}")

    def failure(self, e: dict[str, Any], trigger: str, t: float, d: float, step: int) -> None:
        attempt = int(e.get("attempt") or self.attempts.get(step, 1))
        operator = self.pending_operator.pop(step, None) is not None
        cause = "operator" if operator else failure_cause(trigger, self.detection.get(step), self.step_tee.get(step),
                                                          self.diameter_m, d)
        det = self.detection.get(step)
        where = f"triggered at {_fmt_m(det)}" if det is not None else "no trigger"
        tee = self.step_tee.get(step)
        if tee is not None:
            where += f", tee edge at {_fmt_m(tee.start_m)} by the pipe file"
        if self.step_kinds.get(step, "tbranch") == "tbranch":
            kind, label = "failed attempt", f"attempt {attempt} failed: {cause}"
        else:
            kind, label, where = "step failed", f"step {step} failed: {cause}", f"step {step}"
        row = Observation(t, d, kind, label, step, attempt, cause, f"{trigger}: {e.get('reason', '')} ({where})")
        self.rows.append(row)
        self.failed[(step, attempt)] = row

    def retry(self, e: dict[str, Any], t: float, d: float, step: int | None) -> None:
        if step is None:
            return
        failed = int(e.get("failed_attempt") or 0)
        row = self.failed.get((step, failed))
        if row is None:  # a retry without its failure event (an operator's retry, say)
            cause = "operator" if self.pending_operator.pop(step, None) else "unknown"
            row = Observation(t, d, "failed attempt", f"attempt {failed} failed: {cause}", step, failed, cause,
                              str(e.get("reason", "")))
            self.rows.append(row)
            self.failed[(step, failed)] = row
        self.replace(row, detail=f"{row.detail}; retry {e.get('next_attempt')} after backing off "
                                 f"{_num(e.get('backoff_m')):g} m")

    def replace(self, row: Observation, **kw: Any) -> None:
        i = self.rows.index(row)
        new = Observation(**{**row.as_dict(), **kw})
        self.rows[i] = new
        for key, r in self.failed.items():
            if r is row:
                self.failed[key] = new

    def transition(self, e: dict[str, Any], t: float, d: float, step: int | None) -> None:
        src, dest, trig = str(e.get("from", "")), str(e.get("to", "")), str(e.get("trigger", ""))
        if dest in ("completed", "aborted", "faulted", "interrupted"):
            self.add(e, t, d, "end", f"run {dest}", detail=str(e.get("reason", "")))
            return
        if trig != "settled" or not src.startswith("step"):
            return
        step = int(src[4:].split("_", 1)[0])
        tee = self.step_tee.get(step)
        det = self.detection.get(step)
        at, t_at = (det, self.detection_t.get(step, t)) if det is not None else (d, t)
        attempts = self.attempts.get(step, 1)
        exit_leg = self.step_exit.get(step, "?")
        detail = (f"detected at {_fmt_m(at)}" if det is not None else "no trigger recorded") + f", settled at {_fmt_m(d)}"
        if tee is not None:
            self.tee_rows.add(tee.index)
            p = tee.params
            detail = (f"entered from the {p.entry} line, left by the {p.exit}; " + detail
                      + f"; at {_fmt_m(tee.start_m)} by the pipe file")
        label = _named(f"tee, exit {exit_leg} taken", tee)
        self.rows.append(Observation(t_at, at, "tee", label, step, attempts, "", f"{attempts} attempt(s); {detail}",
                                     tee.start_m if tee is not None else None))

    def tee_not_passed(self, e: dict[str, Any], step: int, t: float, d: float) -> None:
        """A T-branch step that ran out of attempts: its tee is in the table too, as not passed."""
        if self.step_kinds.get(step, "tbranch") != "tbranch":
            return
        tee = self.step_tee.get(step)
        attempts = int(e.get("attempts") or self.attempts.get(step, 1))
        detail = f"{attempts} attempt(s), retries exhausted"
        if tee is not None:
            self.tee_rows.add(tee.index)
            detail += f"; entered from the {tee.params.entry} line; at {_fmt_m(tee.start_m)} by the pipe file"
        label = _named(f"tee, exit {self.step_exit.get(step, '?')} not taken", tee)
        self.rows.append(Observation(t, d, "tee", label, step, attempts, "", detail,
                                     tee.start_m if tee is not None else None))

    def features(self, track: Sequence[tuple[float, float]]) -> None:
        """Bends (and tees no T-branch step went through) where odometry first reaches them."""
        for span in self.spans:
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


_HANDLERS = {
    "run_started": _Fold.run_started,
    "resumed": _Fold.resumed,
    "inspection_started": _Fold.inspection,
    "detector_armed": _Fold.armed,
    "detection": _Fold.detected,
    "phase_ended": _Fold.phase_ended,
    "operator_command": _Fold.operator,
    "control_changed": _Fold.control,
    "retry": _Fold.retry,
    "retries_exhausted": _Fold.exhausted,
    "transition": _Fold.transition,
    "capture": _Fold.capture,
}


def observation_rows(
    mission: Any,
    events: Iterable[dict[str, Any]],
    pipe: PipeNetwork | None = None,
    track: Sequence[tuple[float, float]] | None = None,
) -> list[Observation]:
    """The observations of a run, in time order (a pure function of its arguments).

    ``mission`` is a :class:`Mission` or a ``LoadedMission`` (whose pipe is used
    when ``pipe`` is None); ``track`` the (t_s, odometry_m) of every telemetry
    row, which places the bends exactly (without it, the events' own positions).
    """
    if pipe is None:
        pipe = getattr(mission, "pipe", None)
    model = getattr(mission, "mission", mission)
    fold = _Fold(model if isinstance(model, Mission) else None, pipe if isinstance(pipe, PipeNetwork) else None)
    points: list[tuple[float, float]] = []
    for e in events:
        if not isinstance(e, dict):
            continue
        fold.event(e)
        t, d = _num(e.get("t_s")), _num(e.get("distance_m"))
        if math.isfinite(t) and math.isfinite(d):
            points.append((t, d))
    fold.features(track if track else points)
    order = {"start": 0, "end": 2}
    return sorted(fold.rows, key=lambda r: (order.get(r.kind, 1), r.t_s if math.isfinite(r.t_s) else 0.0))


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
    from airo_mission.report.files import write_atomic  # the one atomic writer (lazily: no cycle)

    write_atomic(Path(run_dir) / OBSERVATIONS_CSV, rows_to_csv(rows), durable=durable)
    write_atomic(Path(run_dir) / OBSERVATIONS_JSON, rows_to_json(mission_name, rows), durable=durable)
