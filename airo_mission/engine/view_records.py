"""What a finished run did, in event order: the attempts of its steps and the timeline every record shows.

Part of the run's one fold (:class:`~airo_mission.engine.view.RunView`,
issue 24 item 3): the observations table (``telemetry/observations.py``), the
report (which shows that table, its faults and plots) and the campaign's
attempts and causes (``campaign/trial.py``) are renderers over these
records, so none of them folds events on its own and they cannot disagree.

- :class:`Attempt`: one attempt of a step (``attempt_started`` ...
  ``attempt_ended``), with its arming, its detections, how it ended and the
  failure event that ended it; :class:`Phase`: one phase of a step;
- the timeline: one typed record per event a record shows (:data:`Record`),
  in event order: starts, resumes, inspections, faults and stops
  (:class:`Incident`), operator commands, control
  hand-overs, captures, the failures of steps (:class:`Failure`, with the
  retry or the exhaustion that followed), tees passed (:class:`Passage`) and
  the ends of the run's segments (:class:`End`).

Times are frame times [s], distances odometry [m] as the events record them
(NaN where an event gave none). :class:`TimelineFold` keeps the state that
links the records (the newest failure of each attempt, an accepted operator
command that fails the next attempt of its step); RunView feeds it every
event of a finished run's fold (a live view does not keep a timeline).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "FAULT_EVENTS", "STOP_EVENTS", "TERMINAL_STATES", "OPERATOR_FAILS", "Incident", "Inspection", "Attempt", "Phase",
    "Failure", "Retry", "Exhausted", "Passage", "Started", "Resume", "Command", "ControlChange", "Captured", "End",
    "Record", "TimelineFold",
]

#: faults of the robot, its sensors, its link or the record
FAULT_EVENTS = frozenset({"fault", "frames_lost", "brake_send_failed", "safe_stop_failed", "command_resend_failed",
                          "recording_failed"})
#: stops that are not a normal end
STOP_EVENTS = frozenset({"interrupted", "operator_brake", "hold_timeout"})
#: the states a run ends in (a transition to one of them ends the run, or a segment of it)
TERMINAL_STATES = frozenset({"completed", "aborted", "faulted", "interrupted"})
#: accepted operator commands that end the running attempt of their step as a failure
OPERATOR_FAILS = frozenset({"retry", "skip", "abort"})


def num(v: Any) -> float:
    """A number of an event as a float (NaN when it is not one): the records never hold None for a time."""
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def integer(v: Any) -> int | None:
    return v if isinstance(v, int) and not isinstance(v, bool) else None


@dataclass(frozen=True, slots=True)
class Incident:
    """A fault or a stop, where and when it happened."""

    t_s: float
    distance_m: float
    event: str
    kind: str
    reason: str
    step: int | None
    text: str

    @property
    def is_fault(self) -> bool:
        return self.event in FAULT_EVENTS


@dataclass(frozen=True, slots=True)
class Inspection:
    """An inspection stop with its observation code and note (either may be empty)."""

    t_s: float
    distance_m: float
    label: str
    dwell_s: float
    code: str
    note: str


@dataclass(slots=True)
class Attempt:
    """One attempt of a step: started, armed, triggered, ended (each None/NaN until its event came)."""

    step: int
    attempt: int
    t_s: float
    distance_m: float
    #: when and where the step's detector was armed for this attempt [s], [m] (a T-branch's approach),
    #: None if never; the detector's name and its parameters for the attempt, in their own units
    armed_t_s: float | None = None
    armed_m: float | None = None
    detector: str = ""
    params: dict[str, Any] = field(default_factory=dict)
    #: (t_s, distance_m) of each ``detection`` event of the attempt
    detections: list[tuple[float, float]] = field(default_factory=list)
    ended_t_s: float | None = None
    ended_m: float | None = None
    #: True: the attempt did what it was for; False: it failed; None: it has not ended (a killed run)
    succeeded: bool | None = None
    #: the trigger that ended it (``settled``, ``joint_overload``, ``retry`` ...) and its reason
    end_trigger: str = ""
    end_reason: str = ""
    #: the step's failure event that ended this attempt (its first), None if none did (a fault, a stop);
    #: a later one of the same attempt (an operator's abort in its back-off) is in the timeline
    failure: Failure | None = None

    @property
    def failed(self) -> bool:
        return self.succeeded is False


@dataclass(slots=True)
class Phase:
    """One phase of a step (``phase_entered`` ... ``phase_ended``: a T-branch's approach, traverse ...)."""

    step: int | None
    phase: str
    t_s: float
    distance_m: float
    #: when and where it ended and the trigger that ended it (None / "" while it runs)
    ended_t_s: float | None = None
    ended_m: float | None = None
    trigger: str = ""
    reason: str = ""


@dataclass(frozen=True, slots=True)
class Retry:
    """A ``retry`` event: the failed attempt is retried after backing off ``backoff_m``."""

    t_s: float
    distance_m: float
    step: int
    failed_attempt: int
    next_attempt: int | None
    backoff_m: float
    reason: str


@dataclass(slots=True)
class Failure:
    """A step's failure event (``missed_junction``, ``joint_overload``, ``stalled`` ...), with what followed it.

    ``recorded`` is False for a failure only a ``retry`` event tells of (an
    operator's retry has no failure event): its ``name`` is "" and its
    ``reason`` the retry's. ``trigger_m``: where the attempt's detector fired
    (None: it did not). ``operator``: the accepted operator command that ended
    the attempt ("" when it failed on its own).
    """

    t_s: float
    distance_m: float
    name: str
    step: int
    attempt: int
    reason: str
    trigger_m: float | None
    operator: str = ""
    recorded: bool = True
    retry: Retry | None = None
    #: the step ran out of attempts with this failure (``retries_exhausted``)
    exhausted: bool = False


@dataclass(frozen=True, slots=True)
class Exhausted:
    """A step that ran out of attempts (``retries_exhausted``) after ``attempts`` of them."""

    t_s: float
    distance_m: float
    step: int
    attempts: int


@dataclass(frozen=True, slots=True)
class Passage:
    """A T-branch step that settled past its tee: where it was triggered (``trigger_*``) and settled."""

    t_s: float
    distance_m: float
    step: int
    attempts: int
    #: the trigger of the attempt that passed (None: no trigger was recorded)
    trigger_t_s: float | None
    trigger_m: float | None


@dataclass(frozen=True, slots=True)
class Started:
    """A ``run_started`` (one per segment of the run)."""

    t_s: float
    distance_m: float
    mission: str
    seed: int | None


@dataclass(frozen=True, slots=True)
class Resume:
    """A ``resumed``: a new segment from checkpoint ``checkpoint``, at ``step`` / ``attempt``."""

    t_s: float
    distance_m: float
    step: int | None
    attempt: int | None
    checkpoint: int | None


@dataclass(frozen=True, slots=True)
class Command:
    """An operator command, accepted or refused (``reason``); ``text``: a note's text ("" otherwise)."""

    t_s: float
    distance_m: float
    command: str
    accepted: bool
    source: str
    reason: str
    text: str
    step: int | None


@dataclass(frozen=True, slots=True)
class ControlChange:
    """A hand-over of the control lock: ``holder`` now ("" nobody), ``previous``, ``by`` what."""

    t_s: float
    distance_m: float
    holder: str
    previous: str
    by: str
    step: int | None


@dataclass(frozen=True, slots=True)
class Captured:
    """A ``capture`` of an inspect step: its files, or why it failed (``ok`` False, ``message``)."""

    t_s: float
    distance_m: float
    label: str
    capture: str
    ok: bool
    files: tuple[str, ...]
    message: str
    step: int | None


@dataclass(slots=True)
class End:
    """A transition to a terminal state; ``segment_end`` once a later resume went on from it."""

    t_s: float
    distance_m: float
    state: str
    reason: str
    segment_end: bool = False


#: what the timeline holds
Record = (Started | Resume | Inspection | Incident | Command | ControlChange | Captured | Failure | Exhausted
          | Passage | End)


@dataclass
class TimelineFold:
    """The attempts and the timeline of a run, folded from its events (fed by RunView)."""

    attempts: list[Attempt] = field(default_factory=list)
    timeline: list[Record] = field(default_factory=list)
    #: every ``retry`` event, in order (also on the failure it retries)
    retries: list[Retry] = field(default_factory=list)
    #: every phase of every step, in the order they were entered
    phases: list[Phase] = field(default_factory=list)
    #: (from, trigger, to) of every transition, in order (the state graph of a recorded run)
    transitions: list[tuple[str, str, str]] = field(default_factory=list)
    #: step -> the attempt its detector was armed for last (the attempt a failure without one belongs to)
    armed: dict[int, int] = field(default_factory=dict)
    #: step -> (t_s, distance_m) of its current attempt's trigger
    trigger: dict[int, tuple[float, float]] = field(default_factory=dict)
    _attempt_at: dict[tuple[int, int], Attempt] = field(default_factory=dict)
    _failure_at: dict[tuple[int, int], Failure] = field(default_factory=dict)
    #: step -> an accepted command that fails its next attempt (retry, skip, abort)
    _pending: dict[int, str] = field(default_factory=dict)

    # ------------------------------------------------------------- attempts
    def attempt(self, step: int, attempt: int, t: float, d: float) -> Attempt:
        """The newest record of ``(step, attempt)``, made when its first event comes."""
        rec = self._attempt_at.get((step, attempt))
        if rec is None:
            rec = self._attempt_at[(step, attempt)] = Attempt(step, attempt, t, d)
            self.attempts.append(rec)
        return rec

    def attempt_started(self, e: dict[str, Any], t: float, d: float) -> None:
        step, attempt = integer(e.get("step")), integer(e.get("attempt"))
        if step is not None and attempt is not None:
            rec = self._attempt_at[(step, attempt)] = Attempt(step, attempt, t, d)
            self.attempts.append(rec)

    def attempt_ended(self, e: dict[str, Any], t: float, d: float) -> None:
        step, attempt = integer(e.get("step")), integer(e.get("attempt"))
        if step is None or attempt is None:
            return
        rec = self.attempt(step, attempt, t, d)
        rec.ended_t_s, rec.ended_m = t, d
        rec.succeeded = bool(e.get("succeeded"))
        rec.end_trigger, rec.end_reason = str(e.get("trigger") or ""), str(e.get("reason") or "")

    def armed_for(self, e: dict[str, Any], t: float, d: float) -> None:
        step = integer(e.get("step"))
        if step is None:
            return
        self.trigger.pop(step, None)
        self.armed[step] = int(e.get("attempt") or 1)
        rec = self.attempt(step, self.armed[step], t, d)
        if rec.armed_t_s is None:
            params = e.get("params")
            rec.armed_t_s, rec.armed_m = t, d
            rec.detector, rec.params = str(e.get("detector", "detector")), params if isinstance(params, dict) else {}

    def detected(self, e: dict[str, Any], t: float, d: float) -> None:
        step = integer(e.get("step"))
        if step is not None:
            self.trigger[step] = (t, d)
            attempt = integer(e.get("attempt"))
            self.attempt(step, attempt if attempt is not None else self.armed.get(step, 1), t, d).detections.append(
                (t, d))

    def phase_entered(self, e: dict[str, Any], t: float, d: float) -> None:
        self.phases.append(Phase(integer(e.get("step")), str(e.get("phase", "")), t, d))

    def phase_ended(self, e: dict[str, Any], t: float, d: float) -> None:
        """The phase ends; a tee passed straight has no detection event: its trigger is the approach's end."""
        step = integer(e.get("step"))
        name = str(e.get("phase", ""))
        ph = next((ph for ph in reversed(self.phases) if ph.ended_t_s is None and ph.phase == name), None)
        if ph is not None:
            ph.ended_t_s, ph.ended_m = t, d
            ph.trigger, ph.reason = str(e.get("trigger") or ""), str(e.get("reason") or "")
        if step is not None and e.get("phase") == "approach" and e.get("trigger") == "junction_detected":
            self.trigger.setdefault(step, (t, d))

    def trigger_m(self, step: int) -> float | None:
        hit = self.trigger.get(step)
        return None if hit is None else hit[1]

    # ------------------------------------------------------------- failures
    def failure(self, e: dict[str, Any], name: str, t: float, d: float, step: int) -> None:
        attempt = int(e.get("attempt") or self.armed.get(step, 1))
        rec = Failure(t, d, name, step, attempt, str(e.get("reason", "")), self.trigger_m(step),
                      operator=self._pending.pop(step, ""))
        self.timeline.append(rec)
        self._failure_at[(step, attempt)] = rec
        owner = self.attempt(step, attempt, t, d)
        owner.failure = owner.failure or rec

    def retry(self, e: dict[str, Any], t: float, d: float) -> None:
        step = integer(e.get("step"))
        if step is None:
            return
        failed = int(e.get("failed_attempt") or 0)
        retry = Retry(t, d, step, failed, integer(e.get("next_attempt")), num(e.get("backoff_m")),
                      str(e.get("reason", "")))
        self.retries.append(retry)
        rec = self._failure_at.get((step, failed))
        if rec is None:  # a retry without its failure event (an operator's retry, say)
            rec = Failure(t, d, "", step, failed, retry.reason, None, operator=self._pending.pop(step, ""),
                          recorded=False)
            self.timeline.append(rec)
            self._failure_at[(step, failed)] = rec
            owner = self.attempt(step, failed, t, d)
            owner.failure = owner.failure or rec
        rec.retry = retry

    def exhausted(self, e: dict[str, Any], t: float, d: float) -> None:
        step = integer(e.get("step"))
        if step is None:
            return
        rec = self._failure_at.get((step, int(e.get("attempts") or 0)))
        if rec is not None:
            rec.exhausted = True
        self.timeline.append(Exhausted(t, d, step, int(e.get("attempts") or self.armed.get(step, 1))))

    def command(self, e: dict[str, Any], t: float, d: float) -> None:
        cmd = str(e.get("command", "?"))
        accepted = bool(e.get("accepted"))
        step = integer(e.get("step"))
        args = e.get("args")
        text = str(args["text"]) if cmd == "note" and isinstance(args, dict) and args.get("text") else ""
        self.timeline.append(Command(t, d, cmd, accepted, str(e.get("source") or "operator"),
                                     str(e.get("reason") or ""), text, step))
        if accepted and cmd in OPERATOR_FAILS:
            for s in ([step] if step is not None else list(self.armed)):
                self._pending[s] = cmd

    # ------------------------------------------------------------- the rest of the timeline
    def transition(self, e: dict[str, Any], t: float, d: float, step: int | None) -> None:
        """A terminal state ends the run (or its segment); ``settled`` out of a step passes its tee."""
        self.transitions.append((str(e.get("from")), str(e.get("trigger")), str(e.get("to"))))
        dest = str(e.get("to", ""))
        if dest in TERMINAL_STATES:
            self.timeline.append(End(t, d, dest, str(e.get("reason", ""))))
        elif step is not None and e.get("trigger") == "settled":
            hit = self.trigger.get(step)
            self.timeline.append(Passage(t, d, step, self.armed.get(step, 1), None if hit is None else hit[0],
                                         None if hit is None else hit[1]))

    def resumed(self, e: dict[str, Any], t: float, d: float) -> None:
        """A new segment: the earlier segments' ends are not the run's end."""
        for rec in self.timeline:
            if isinstance(rec, End):
                rec.segment_end = True
        self.timeline.append(Resume(t, d, integer(e.get("step")), integer(e.get("attempt")),
                                    integer(e.get("checkpoint"))))

    def started(self, e: dict[str, Any], t: float, d: float) -> None:
        self.timeline.append(Started(t, d, str(e.get("mission", "?")), integer(e.get("seed"))))

    def control(self, e: dict[str, Any], t: float, d: float) -> None:
        self.timeline.append(ControlChange(t, d, str(e.get("holder") or ""), str(e.get("previous") or ""),
                                           str(e.get("by") or ""), integer(e.get("step"))))

    def capture(self, e: dict[str, Any], t: float, d: float) -> None:
        self.timeline.append(Captured(t, d, str(e.get("label", "capture")), str(e.get("capture", "capture")),
                                      e.get("ok") is not False, tuple(str(f) for f in e.get("files") or []),
                                      str(e.get("message", "")), integer(e.get("step"))))
