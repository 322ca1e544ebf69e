"""Resuming a run from its record: which node, how much of it remains by chainage, where the robot is.

A resumed run goes on in the same run directory. :func:`resume_plan` reads
the run's own events (:class:`ResumePlan`): the step the run was stopped in
(the checkpoint's), its attempt, the phase, how far into that phase the
robot had got by chainage (and time, for an inspection's dwell) and where
it stopped. The step then goes on with what remains of it, from where the
robot is: a straight stopped 8 m into 15 m drives 7 m more; a tbranch
stopped mid-traverse backs off first and approaches again with the same
attempt; one stopped in a retry's back-off goes on reversing, its failed
attempt on record (the retry budget is not refilled).

A real robot is where it stopped and its odometry goes on. A fresh
simulation starts at the pipe's entry, so
:func:`airo_mission.engine.catch_up.catch_up` first re-drives it silently,
segment by segment with the record's operator commands, to the tick the run
stopped at, and brakes it as the run did: the simulated robot is where the
stopped run left it (no jump back). Frame times are shifted by a constant
(:class:`FrameShift`) so that time goes on from the run's last record. Files
a backend wrote into the run directory (a CAN frame log) are kept under a
segment name (``frames.blf`` → ``frames.part1.blf``). docs/engine.md,
"Checkpoint and resume", says what this means per backend.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from airo_mission.engine.checkpoint import (
    CHECKPOINT_FILE,
    Checkpoint,
    ResumeError,
    last_row,
    load_checkpoint,
)
from airo_mission.engine.compiler import step_state
from airo_mission.engine.frame_shift import FrameShift, ShiftedBackend
from airo_mission.engine.plan import Plan
from airo_mission.engine.progress import Progress
from airo_mission.engine.reducer import SummaryReducer
from airo_mission.mission.loader import LoadedMission
from airo_mission.printable import printable
from airo_mission.telemetry.rows import COLUMNS
from airo_mission.telemetry.run_dir import EVENTS_FILE, MISSION_FILE, SUMMARY_FILE, TELEMETRY_FILE

__all__ = ["FrameShift", "ShiftedBackend", "ResumePoint", "ResumePlan", "resume_plan", "prepare_resume",
           "set_aside_backend_files", "ENGINE_FILES", "earlier_events", "check_steps_before", "progress_record",
           "progress_from_record", "RESUME", "resumed_plan"]

#: The trigger that takes a resumed run from ``idle`` to the step (or phase) it goes on with.
RESUME = "resume"

#: The engine's own files in a run directory (appended to or rewritten by a resume).
ENGINE_FILES = frozenset({
    MISSION_FILE, TELEMETRY_FILE, EVENTS_FILE, SUMMARY_FILE, CHECKPOINT_FILE,
    # rewritten at the end of every segment from the whole run (observations), or kept as they are
    "observations.csv", "observations.json", "pipe.yaml", "job.json", "summary.previous.json",
})


@dataclass
class ResumePlan:
    """Which node a resumed run enters, how much of it remains, and where (and at which tick) the run stopped."""

    step: int
    attempt: int
    #: how far into the step (None: it is entered afresh, e.g. the run stopped between steps)
    progress: Progress | None
    #: the step's ``started_s`` as first recorded (a step that goes on keeps its start)
    started_s: float | None
    stopped_t_s: float
    stopped_distance_m: float
    #: ticks the run had made when it stopped (the resumed run counts on from here; the re-drive stops here)
    stopped_ticks: int


@dataclass
class ResumePoint:
    """A checked checkpoint plus what the run directory says about the moment the run stopped."""

    run_dir: Path
    checkpoint: Checkpoint
    #: complete telemetry rows already recorded
    rows: int
    last_t_s: float
    last_odometry_m: float
    plan: ResumePlan
    #: the run's earlier records (events.jsonl's complete lines), read once
    events: list[dict[str, Any]] = field(default_factory=list)
    #: backend files renamed out of the way: (old name, new name)
    set_aside: list[tuple[str, str]] = field(default_factory=list)

    @property
    def step(self) -> int:
        return self.plan.step

    @property
    def attempt(self) -> int:
        return self.plan.attempt

    def record(self) -> dict[str, Any]:
        """This resume, as kept in later checkpoints and the summary's ``resumes`` list."""
        plan = self.plan
        return {
            "checkpoint": self.checkpoint.seq,
            "step": self.step,
            "attempt": self.attempt,
            "checkpoint_t_s": self.checkpoint.t_s,
            "checkpoint_distance_m": self.checkpoint.distance_m,
            "stopped_t_s": plan.stopped_t_s,
            "stopped_distance_m": plan.stopped_distance_m,
            "stopped_ticks": plan.stopped_ticks,
            "progress": progress_record(plan.progress),
            "continues": plan.progress is not None,
            "started_s": plan.started_s,
        }


def progress_record(progress: Progress | None) -> dict[str, Any] | None:
    """A Progress as the ``resumed`` event records it (the re-drive of that segment reads it back)."""
    if progress is None:
        return None
    return {"attempt": progress.attempt, "phase": progress.phase, "stopped_phase": progress.stopped_phase,
            "done_m": progress.done_m, "done_s": progress.done_s, "attempt_ended": progress.attempt_ended,
            "recorded": sorted(progress.recorded), "state": progress.state}


def progress_from_record(doc: Any) -> Progress | None:
    """The Progress a ``resumed`` event recorded (None when it recorded none or something else)."""
    if not isinstance(doc, dict):
        return None
    try:
        return Progress(
            attempt=int(doc["attempt"]), phase=None if doc.get("phase") is None else str(doc["phase"]),
            stopped_phase=None if doc.get("stopped_phase") is None else str(doc["stopped_phase"]),
            done_m=float(doc.get("done_m") or 0.0), done_s=float(doc.get("done_s") or 0.0),
            attempt_ended=bool(doc.get("attempt_ended")), recorded=frozenset(map(str, doc.get("recorded") or ())),
            state=dict(doc["state"]) if isinstance(doc.get("state"), dict) else None,
        )
    except (KeyError, TypeError, ValueError):
        return None


def resumed_plan(plan: Plan, step: int, attempt: int, progress: Progress | None) -> Plan:
    """``plan`` with the trigger RESUME from ``idle`` into the step (its phase, if it goes on in one).

    The step gets its attempt and progress before the first tick; the
    session's resumed run and the re-drive of an earlier resumed segment
    both enter through here, so the two behave alike.
    """
    out = copy.copy(plan)
    out.spec = copy.deepcopy(plan.spec)
    dest = step_state(step)
    if progress is not None and progress.phase is not None and progress.phase in type(plan.steps[step]).spec.phases:
        dest = f"{dest}_{progress.phase}"
    out.spec.transitions.append({"trigger": RESUME, "source": "idle", "dest": dest})
    plan.steps[step].resume_at(attempt, progress)
    return out


def _int(value: Any) -> int | None:
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def _float(value: Any) -> float | None:
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else None


#: the phase a resumed node enters for the phase it was stopped in (none differ: every phase goes on where it
#: was; a traverse goes on with its trajectory from the joint the brake held, as a pre-empted one finishes it:
#: backing out with the head in the side opening over-torques the joint). docs/engine.md, "Checkpoint and resume".
_RESUME_PHASE: dict[str, str] = {}
#: events of a step that a resumed one must not record twice
_RECORDED_ONCE = frozenset({"inspection_started", "capture"})


class _NodeTracker:
    """Folds events into where the current node (step and phase) began, by chainage and time.

    A ``resumed`` event carries the progress its segment started with; the
    node it continues then counts on from it (a run stopped twice in the same
    straight adds both parts).
    """

    def __init__(self) -> None:
        self.step: int | None = None
        self.attempt = 1
        self.attempt_ended = False
        self.phase: str | None = None
        self.anchor_m = 0.0
        self.anchor_s = 0.0
        self.base_m = 0.0
        self.base_s = 0.0
        self.started_s: float | None = None
        self.recorded: set[str] = set()
        #: once-only events since the last step boundary (an inspection's come before its step_entered)
        self.pending: set[str] = set()
        self.carry: Progress | None = None
        self.carry_stopped: str | None = None
        self.stopped_phase: str | None = None
        #: when the current traverse began (a settle's attempt timeout counts from the trigger)
        self.trigger_s: float | None = None
        #: the current step's ``step_state`` at its latest checkpoint (Progress.state)
        self.state: dict[str, Any] | None = None

    def event(self, e: dict[str, Any]) -> None:
        name, t, d = e.get("event"), _float(e.get("t_s")), _float(e.get("distance_m"))
        step = _int(e.get("step"))
        if name == "resumed":
            self.carry = progress_from_record(e.get("progress"))
        elif name == "step_entered" and step is not None:
            self._enter_step(e, step, t, d)
        elif step is not None and step == self.step and name in ("phase_entered", "attempt_started", "attempt_ended"):
            self._in_step(e, str(name), t, d)
        elif name == "checkpoint" and step is None and _int(e.get("resume_step")) == self.step:
            state = e.get("step_state")
            self.state = dict(state) if isinstance(state, dict) else None
        elif name == "step_ended":
            self.pending = set()
            if step == self.step and e.get("result") in ("completed", "skipped"):
                self.step = None
        elif name in _RECORDED_ONCE:
            self.pending.add(str(name))
            self.recorded.add(str(name))

    def _in_step(self, e: dict[str, Any], name: str, t: float | None, d: float | None) -> None:
        """A phase or an attempt of the current step began or ended."""
        if name == "phase_entered":
            self._enter_phase(str(e.get("phase")), t, d)
        else:
            self._attempt(e, name == "attempt_ended")

    def _attempt(self, e: dict[str, Any], ended: bool) -> None:
        """An attempt of the current step started (its number) or ended (a back-off then goes on after it)."""
        if not ended:
            self.attempt = _int(e.get("attempt")) or self.attempt
        self.attempt_ended = ended

    def _enter_step(self, e: dict[str, Any], step: int, t: float | None, d: float | None) -> None:
        carry = self.carry if self.carry is not None and step == self.step else None
        self.step, self.phase = step, None
        self.started_s = _float(e.get("started_s"))
        self.attempt, self.attempt_ended = _int(e.get("attempt")) or 1, False
        if carry is None:
            self.recorded = set(self.pending)
        self.state = carry.state if carry is not None else None
        self.pending = set()
        self.carry = carry
        self._anchor(t, d, carry if carry is not None and carry.phase is None else None)

    def _enter_phase(self, phase: str, t: float | None, d: float | None) -> None:
        carry = self.carry if self.carry is not None and self.carry.phase == phase else None
        self.phase = phase
        self._anchor(t, d, carry)
        self.carry = None
        if phase == "traverse" and carry is None:
            self.trigger_s = t
        elif phase == "settle" and carry is None and self.trigger_s is not None and t is not None:
            self.base_s = t - self.trigger_s  # a settle's time counts from the trigger

    def _anchor(self, t: float | None, d: float | None, carry: Progress | None) -> None:
        self.anchor_m = d if d is not None else 0.0
        self.anchor_s = t if t is not None else 0.0
        self.base_m = carry.done_m if carry is not None else 0.0
        self.base_s = carry.done_s if carry is not None else 0.0
        self.stopped_phase = carry.stopped_phase if carry is not None else None
        if carry is not None:
            self.recorded |= carry.recorded
            self.attempt_ended = carry.attempt_ended

    def progress(self, stopped_t_s: float, stopped_m: float) -> Progress:
        """How far the current node had got at the stop (``done_m`` along the phase's direction)."""
        phase = self.phase
        sign = -1.0 if phase == "backoff" else 1.0
        stopped_phase = self.stopped_phase or phase
        resume_phase = _RESUME_PHASE.get(phase or "", phase)
        if resume_phase != phase:  # into the settle: none of it driven yet, the time since the trigger goes on
            return Progress(self.attempt, resume_phase, stopped_phase, 0.0, self.base_s + stopped_t_s - self.anchor_s,
                            False, frozenset(self.recorded))
        return Progress(
            attempt=self.attempt, phase=phase, stopped_phase=stopped_phase,
            done_m=max(0.0, self.base_m + sign * (stopped_m - self.anchor_m)),
            done_s=max(0.0, self.base_s + stopped_t_s - self.anchor_s),
            attempt_ended=self.attempt_ended, recorded=frozenset(self.recorded), state=self.state,
        )


def resume_plan(
    events: list[dict[str, Any]], cp: Checkpoint, *, rows: int, last_row: tuple[float, float] | None, period_s: float
) -> ResumePlan:
    """The plan for resuming after ``events`` (the run's record so far) at checkpoint ``cp``.

    Where the run stopped is the latest of its last telemetry row and its
    last event (either file may have lost a tail); the ticks it had made are
    ``run_ended``'s count, or what the rows and the time since the start
    imply (a SIGKILL leaves no ``run_ended``).
    """
    tracker = _NodeTracker()
    t_s, d_m = (last_row if last_row is not None else (cp.t_s, cp.distance_m))
    ended: int | None = None  # run_ended's tick count in the last segment
    for e in events:
        tracker.event(e)
        et, ed = _float(e.get("t_s")), _float(e.get("distance_m"))
        if et is not None and et >= t_s and ed is not None:
            t_s, d_m = et, ed
        if e.get("event") == "run_ended":
            ended = _int(e.get("ticks"))
        elif e.get("event") == "resumed":
            ended = None
    if ended is not None:
        ticks = max(ended, rows)
    else:  # killed: the rows written, or as many periods as its last record is after the start
        ticks = max(rows, cp.ticks, int(round((t_s - cp.t0_s) / period_s)) + 1 if period_s > 0 else 0)
    k = cp.resume_step
    if tracker.step != k:  # stopped between steps: the checkpoint's step begins afresh
        return ResumePlan(k, cp.resume_attempt, None, None, t_s, d_m, ticks)
    progress = tracker.progress(t_s, d_m)
    return ResumePlan(k, progress.attempt, progress, tracker.started_s, t_s, d_m, ticks)


def _check_columns(run_dir: Path, cp: Checkpoint) -> None:
    """Appending rows of another layout under the file's header would make it unreadable; appending this run's
    rows after another run's (a telemetry.csv copied in), or after a later segment's, would make it refused."""
    path = run_dir / TELEMETRY_FILE
    if not path.is_file():
        return
    with open(path, "rb") as f:
        header = f.readline().decode("utf-8", "replace").rstrip("\n")
        f.seek(0, os.SEEK_END)
        f.seek(max(0, f.tell() - 8192))
        tail = f.read().decode("utf-8", "replace")
    if header and tuple(header.split(",")) != COLUMNS:
        raise ResumeError(
            f"--resume {run_dir}: its telemetry.csv has the columns of another airo-mission version "
            f"({len(header.split(','))} columns, this one writes {len(COLUMNS)}); resume it with the version "
            "that made it"
        )
    lines = tail[: tail.rfind("\n") + 1].splitlines()  # whole lines (a torn last one is trimmed before appending)
    cells = lines[-1].split(",") if lines and lines[-1] != header else []
    if len(cells) != len(COLUMNS):
        return  # no row yet (or a row the readers will refuse at its line)
    run_id = cells[COLUMNS.index("run_id")]
    if cp.run_id and run_id != cp.run_id:
        raise ResumeError(f"--resume {run_dir}: its telemetry.csv ends with rows of run {printable(run_id)}, not "
                          f"of run {printable(cp.run_id)} (checkpoint.json's): not this run's telemetry")


def prepare_resume(run_dir: Path, loaded: LoadedMission, period_s: float = 0.05) -> ResumePoint:
    """Load and check the checkpoint, plan the resume (ResumeError on any problem); nothing is changed on disk yet."""
    run_dir = Path(run_dir)
    cp = load_checkpoint(run_dir, loaded)
    _check_columns(run_dir, cp)
    tail = last_row(run_dir)
    rows = 0 if tail is None else tail[0]
    events = earlier_events(run_dir)
    plan = resume_plan(events, cp, rows=rows, last_row=None if tail is None else tail[1:], period_s=period_s)
    return ResumePoint(run_dir, cp, rows, plan.stopped_t_s, plan.stopped_distance_m, plan, events)


def set_aside_backend_files(point: ResumePoint) -> list[tuple[str, str]]:
    """Rename files that are not the engine's (``frames.blf`` → ``frames.part<N>.blf``)."""
    segment = len(point.checkpoint.resumes) + 1
    moved: list[tuple[str, str]] = []
    for path in sorted(point.run_dir.iterdir()):
        if not path.is_file() or path.name in ENGINE_FILES or path.name.endswith(".tmp") or ".part" in path.name:
            continue
        target = path.with_name(f"{path.stem}.part{segment}{path.suffix}")
        path.replace(target)
        moved.append((path.name, target.name))
    point.set_aside = moved
    return moved


def earlier_events(run_dir: Path) -> list[dict[str, Any]]:
    """The events of a run directory under the one reader's policy (telemetry/record.py, docs/records.md).

    A torn last line is dropped; any other bad line, two runs' records, or
    time running back across a segment is a ResumeError naming the file and
    the line: a resume from a record the readers refuse would only make a
    longer run they refuse (it skipped such lines before).
    """
    from airo_mission.errors import ConfigError
    from airo_mission.telemetry.record import read_run_events

    try:
        log, _ = read_run_events(run_dir)
    except ConfigError as exc:
        raise ResumeError(f"--resume {run_dir}: {exc}") from None
    return log.events


def check_steps_before(reducer: SummaryReducer, point: ResumePoint) -> None:
    """Every step before the checkpoint's completed in the run's own events (a checkpoint skips none)."""
    k = point.step
    steps = reducer.steps
    if len(steps) != point.checkpoint.n_steps:
        raise ResumeError(f"--resume {point.run_dir}: its events.jsonl does not describe this mission's steps")
    bad = next((i for i in range(k) if steps[i].result not in ("completed", "skipped")), None)
    if bad is not None:
        raise ResumeError(
            f"--resume {point.run_dir}: the checkpoint resumes at step {k} but step {bad} did not complete "
            f"({steps[bad].result}) in the run's events; it cannot be trusted to resume from"
        )
