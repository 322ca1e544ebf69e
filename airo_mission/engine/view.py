"""``RunView`` = fold(events, last row): what every reader of a run shows, folded once.

The summary (``summary.json``, :class:`~airo_mission.engine.reducer.SummaryReducer`
is the summary part of this fold), the console's state document
(``operator/console/fold.py``), the terminal view (``operator/snapshot.py``)
and their pipe map (``operator/run_map.py``), the ``/state`` channel of
run.mcap and Foxglove, the observations (``telemetry/observations.py``), the
report and its plots, the campaign and the calibration's traverses read what a
run did from here, so they name the same faults, the same stops, the same
attempts, the same notes and the same detections (docs/records.md, "One fold").

One set of fault kinds: :data:`FAULT_EVENTS` are faults of the robot, its
sensors, its link or the record (a run that has one did not go as planned
for a reason outside the mission); :data:`STOP_EVENTS` are stops that are
not a normal end (Ctrl-C or SIGTERM, the operator's brake, a hold that timed
out). A Ctrl-C is a stop, never a fault. :func:`describe` gives the one text
of either, used everywhere.

Usage::

    view = fold(events, last_row)          # a finished run (the run directory's records)
    view = RunView(kinds, live=True)       # live: an observer of the session, view.event(e) per event
    view.summary()                         # the summary.json document
    view.faults, view.stops, view.notes, view.inspections, view.detections, view.current
    view.entry_m, view.entered_step, view.step_start_m, view.inspecting   # where the run is on its pipe
    view.attempts, view.timeline, view.retries, view.phases, view.transitions   # a finished run's

The attempts and the timeline (engine/view_records.py, typed records) are
what the observations table, the report and the campaign render; a live view
(``live=True``) keeps neither (it runs for hours and shows the current
state). The fold is fed events only, never a row per tick.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from airo_mission.engine.reducer import SummaryReducer
from airo_mission.engine.view_records import (
    FAULT_EVENTS,
    STOP_EVENTS,
    Attempt,
    Incident,
    Inspection,
    Phase,
    Record,
    Retry,
    TimelineFold,
    num,
)

__all__ = ["RunView", "fold", "Incident", "Note", "Inspection", "FAULT_EVENTS", "STOP_EVENTS", "describe",
           "split_state"]

#: how many faults and stops a live view keeps (a finished run's fold keeps every one)
_LIVE_KEEP = 20


def _num(v: Any) -> float:
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else math.nan


def _number(v: Any) -> float | None:
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else None


def describe(e: dict[str, Any]) -> str:
    """The one text of a fault or a stop: ``fault: over_torque 5.36 Nm``, ``interrupted: sigint: ...``."""
    name = str(e.get("event", ""))
    what = e.get("kind") or e.get("error") or ""
    reason = e.get("reason") or ""
    text = ": ".join(str(p) for p in (name, what, reason) if p)
    return text


@dataclass(frozen=True, slots=True)
class Note:
    """An operator's note (``note`` command), at its chainage."""

    t_s: float
    distance_m: float
    text: str
    source: str
    step: int | None


def split_state(state: str) -> tuple[int | None, str | None]:
    """``step1_approach`` -> (1, "approach"); ``completed`` -> (None, None)."""
    if not state.startswith("step"):
        return None, None
    head, _, phase = state[4:].partition("_")
    if not head.isdigit():
        return None, None
    return int(head), phase or None


class RunView(SummaryReducer):
    """The fold of a run's events (and its newest row): the summary and what every view shows.

    ``live=True`` keeps only the newest :data:`_LIVE_KEEP` faults and stops
    (a live view runs for hours); a finished run's fold keeps all.
    """

    def __init__(self, kinds: list[str] | None = None, *, live: bool = False) -> None:
        super().__init__()
        self.kinds = list(kinds or [])
        self.live = live
        self.incidents: list[Incident] = []
        self.notes: list[Note] = []
        self.inspections: list[Inspection] = []
        #: (step, attempt) -> the detection event of that attempt
        self.detections: dict[tuple[int, int], dict[str, Any]] = {}
        self.detector = ""
        self.threshold: tuple[str, float] | None = None  # (name, value) of the armed detector's threshold
        self.hold_reason = ""
        self.last_command = ""
        self.end_reason = ""
        self.current: dict[str, Any] = {"t_s": None, "distance_m": None, "state": "idle", "step": None,
                                        "kind": None, "phase": None, "attempt": 0, "held": False, "result": None}
        #: where the run is on its pipe (operator/run_map.py renders it): the entry odometry the run
        #: recorded (None until ``mission_started``/``resumed`` says it), the step entered last and the
        #: odometry there, the inspect stop under way (with the hold time inside it) and the hold's start
        self.entry_m: float | None = None
        self.entered_step: int | None = None
        self.step_start_m: float | None = None
        self.inspecting: Inspection | None = None
        self.inspect_held_s = 0.0
        self.held_since_s: float | None = None
        #: the attempts and the timeline (engine/view_records.py); None in a live view
        self.records: TimelineFold | None = None if live else TimelineFold()

    # ------------------------------------------------------------- derived lists
    @property
    def faults(self) -> list[Incident]:
        return [i for i in self.incidents if i.is_fault]

    @property
    def stops(self) -> list[Incident]:
        return [i for i in self.incidents if not i.is_fault]

    @property
    def attempts(self) -> list[Attempt]:
        """Every attempt of every step, in the order they started (empty in a live view)."""
        return self.records.attempts if self.records is not None else []

    @property
    def timeline(self) -> list[Record]:
        """Every record the observations show, in event order (empty in a live view)."""
        return self.records.timeline if self.records is not None else []

    @property
    def retries(self) -> list[Retry]:
        """Every retry of an attempt, in order (empty in a live view)."""
        return self.records.retries if self.records is not None else []

    @property
    def phases(self) -> list[Phase]:
        """Every phase of every step, in the order entered (empty in a live view)."""
        return self.records.phases if self.records is not None else []

    @property
    def transitions(self) -> list[tuple[str, str, str]]:
        """(from, trigger, to) of every transition, in order (empty in a live view)."""
        return self.records.transitions if self.records is not None else []

    def step_attempts(self, step: int) -> list[Attempt]:
        """The attempts of one step, in order."""
        return [a for a in self.attempts if a.step == step]

    # ------------------------------------------------------------- the fold
    def event(self, e: dict[str, Any]) -> None:
        super().event(e)
        name = e.get("event")
        handler = _VIEW_HANDLERS.get(name) if isinstance(name, str) else None
        if handler is not None:
            handler(self, e)
        elif name in FAULT_EVENTS or name in STOP_EVENTS:
            self._incident(e)
        if self.records is not None and isinstance(name, str):
            self._record(self.records, e, name, handler is not None)

    def _record(self, records: TimelineFold, e: dict[str, Any], name: str, viewed: bool) -> None:
        """The attempts and the timeline; an event of no known name with a step, a state and a reason fails it."""
        t, d = num(e.get("t_s")), num(e.get("distance_m"))
        handler = _RECORD_HANDLERS.get(name)
        if handler is not None:
            handler(records, e, t, d)
        elif name == "transition":
            records.transition(e, t, d, split_state(str(e.get("from", "")))[0])
        elif viewed or name in FAULT_EVENTS or name in STOP_EVENTS:
            return
        elif isinstance(e.get("step"), int) and not isinstance(e["step"], bool) and "reason" in e and "state" in e:
            records.failure(e, name, t, d, e["step"])

    def _incident(self, e: dict[str, Any]) -> None:
        step = e.get("step") if isinstance(e.get("step"), int) else None
        self.incidents.append(Incident(_num(e.get("t_s")), _num(e.get("distance_m")), str(e.get("event")),
                                       str(e.get("kind") or e.get("error") or ""), str(e.get("reason") or ""),
                                       step, describe(e)))
        if self.live:
            del self.incidents[:-_LIVE_KEEP]
        if self.records is not None:
            self.records.timeline.append(self.incidents[-1])

    def _v_run_started(self, e: dict[str, Any]) -> None:
        kinds = e.get("steps")
        if isinstance(kinds, list):
            self.kinds = [str(k) for k in kinds]
        self._state(e)

    def _v_transition(self, e: dict[str, Any]) -> None:
        state = str(e.get("to", self.current["state"]))
        step, phase = split_state(state)
        kind = self.kinds[step] if step is not None and 0 <= step < len(self.kinds) else None
        self._state(e, state=state, step=step, phase=phase, kind=kind)

    def _v_attempt(self, e: dict[str, Any]) -> None:
        if isinstance(e.get("attempt"), int):
            self._state(e, attempt=e["attempt"])

    def _v_step_entered(self, e: dict[str, Any]) -> None:
        self.entered_step = e.get("step") if isinstance(e.get("step"), int) else None
        self.step_start_m = _number(e.get("distance_m"))  # (an inspect stop's event comes just before)
        self._v_attempt(e)

    def _v_step_ended(self, e: dict[str, Any]) -> None:
        self.inspecting = None

    def _v_entry(self, e: dict[str, Any]) -> None:
        """``mission_started`` / ``resumed``: the entry odometry, chainage 0 of the pipe."""
        value = e.get("entry_odometry_m")
        if isinstance(value, int | float):
            self.entry_m = float(value)

    def _v_hold_started(self, e: dict[str, Any]) -> None:
        self.hold_reason = str(e.get("reason", ""))
        self.held_since_s = _number(e.get("t_s"))
        self._state(e, held=True)

    def _v_hold_ended(self, e: dict[str, Any]) -> None:
        self.hold_reason = ""
        if self.inspecting is not None:
            self.inspect_held_s += _number(e.get("held_s")) or 0.0
        self.held_since_s = None
        self._state(e, held=False)

    def _v_detector_armed(self, e: dict[str, Any]) -> None:
        self.detector = str(e.get("detector", ""))
        params = e.get("params")
        params = params if isinstance(params, dict) else {}
        self.threshold = None
        for key in ("threshold_deg", "threshold_sigma"):
            value = params.get(key)
            if isinstance(value, int | float) and not isinstance(value, bool):
                self.threshold = (key, float(value))
                break

    def _v_detection(self, e: dict[str, Any]) -> None:
        step, attempt = e.get("step"), e.get("attempt")
        if isinstance(step, int) and isinstance(attempt, int):
            self.detections[(step, attempt)] = e

    def _v_operator_command(self, e: dict[str, Any]) -> None:
        verdict = "accepted" if e.get("accepted") else f"refused: {e.get('reason')}"
        self.last_command = f"{e.get('command')} ({e.get('source')}) {verdict}"
        args = e.get("args")
        if e.get("command") == "note" and e.get("accepted") and isinstance(args, dict) and args.get("text"):
            step = e.get("step") if isinstance(e.get("step"), int) else self.current["step"]
            self.notes.append(Note(_num(e.get("t_s")), _num(e.get("distance_m")), str(args["text"]),
                                   str(e.get("source") or "operator"), step))

    def _v_inspection_started(self, e: dict[str, Any]) -> None:
        self.inspections.append(Inspection(_num(e.get("t_s")), _num(e.get("distance_m")), str(e.get("label", "")),
                                           _num(e.get("dwell_s")), str(e.get("code") or ""),
                                           str(e.get("note") or "")))
        self.inspecting, self.inspect_held_s = self.inspections[-1], 0.0
        if self.records is not None:
            self.records.timeline.append(self.inspections[-1])

    def _v_run_ended(self, e: dict[str, Any]) -> None:
        self.end_reason = str(e.get("reason", ""))
        self._state(e, result=e.get("result"), state=str(e.get("final_state", self.current["state"])), held=False)

    def _state(self, e: dict[str, Any], **changes: Any) -> None:
        cur = {**self.current, **changes}
        t, d = _num(e.get("t_s")), _num(e.get("distance_m"))
        cur["t_s"] = t if math.isfinite(t) else None
        cur["distance_m"] = d if math.isfinite(d) else None
        self.current = cur


_VIEW_HANDLERS = {
    "run_started": RunView._v_run_started,
    "transition": RunView._v_transition,
    "mission_started": RunView._v_entry,
    "resumed": RunView._v_entry,
    "step_entered": RunView._v_step_entered,
    "step_ended": RunView._v_step_ended,
    "attempt_started": RunView._v_attempt,
    "hold_started": RunView._v_hold_started,
    "hold_ended": RunView._v_hold_ended,
    "detector_armed": RunView._v_detector_armed,
    "detection": RunView._v_detection,
    "operator_command": RunView._v_operator_command,
    "inspection_started": RunView._v_inspection_started,
    "run_ended": RunView._v_run_ended,
}
assert not (set(_VIEW_HANDLERS) & (FAULT_EVENTS | STOP_EVENTS))  # every fault and stop is an incident

#: the events of the attempts and the timeline (a transition: by its source state's step, in RunView._record)
_RECORD_HANDLERS = {
    "run_started": TimelineFold.started,
    "resumed": TimelineFold.resumed,
    "attempt_started": TimelineFold.attempt_started,
    "attempt_ended": TimelineFold.attempt_ended,
    "detector_armed": TimelineFold.armed_for,
    "detection": TimelineFold.detected,
    "phase_entered": TimelineFold.phase_entered,
    "phase_ended": TimelineFold.phase_ended,
    "operator_command": TimelineFold.command,
    "control_changed": TimelineFold.control,
    "retry": TimelineFold.retry,
    "retries_exhausted": TimelineFold.exhausted,
    "capture": TimelineFold.capture,
}


def fold(events: Iterable[dict[str, Any]], last_row: Any = None, *, rows: int | None = None) -> RunView:
    """The view of a finished (or killed) run: its events folded, its newest row (``t_s``, ``odometry_m``) given.

    ``rows``: how many telemetry rows the run has (the summary's ``ticks``
    when no ``run_ended`` says it).
    """
    view = RunView()
    for e in events:
        view.event(e)
    if last_row is not None:
        view.newest_row(last_row)
    if rows is not None:
        view.rows = rows
    return view
