"""Re-driving a fresh simulation to where a run stopped, so a resumed sim run goes on from there.

Used by the session before a resumed run's first tick (and by ``run --emulate
--resume`` for the emulator's simulator). A simulation cannot be placed
mid-pipe: its state (where the head is, which tees were passed and how, the
joint, the noise generator) comes from driving there. The simulator is
deterministic for a mission and seed, so silent runs of the same mission on
the same backend, one per recorded segment (the first from the start, each
later one entered as that segment's ``resumed`` event recorded it), with the
record's operator commands at their recorded times, reach the tick each
segment stopped at; the backend is then braked there as the run was. The
simulated robot is thus where the stopped run left it: its odometry goes on
(no jump back to the checkpoint). Nothing here is imported by the runner.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from airo_mission.backends.base import BRAKE, Backend
from airo_mission.engine.checkpoint import ResumeError
from airo_mission.engine.clock import SimClock
from airo_mission.engine.entry import Entry
from airo_mission.engine.operator import OperatorCommand, parse_command
from airo_mission.engine.plan import make_plan
from airo_mission.engine.progress import Progress
from airo_mission.engine.resume import (
    RESUME,
    FrameShift,
    ResumePoint,
    ShiftedBackend,
    progress_from_record,
    resumed_plan,
)
from airo_mission.engine.runner import Runner
from airo_mission.errors import AiroMissionError
from airo_mission.mission.loader import LoadedMission

__all__ = ["catch_up", "RecordedCommands"]


class RecordedCommands:
    """The record's operator commands, due again at their recorded run time (an ``OperatorScript`` look-alike)."""

    def __init__(self, commands: list[tuple[float, OperatorCommand]], period_s: float) -> None:
        self.commands = commands
        self.tolerance_s = period_s / 2.0
        self._next = 0

    def poll(self, run_t_s: float, distance_m: float) -> list[OperatorCommand]:
        due = []
        while self._next < len(self.commands) and run_t_s >= self.commands[self._next][0] - self.tolerance_s:
            due.append(self.commands[self._next][1])
            self._next += 1
        return due


@dataclass
class _Segment:
    """One recorded segment of the run: how it was entered, and the tick it stopped at."""

    resumed: dict[str, Any] | None
    end_ticks: int
    commands: list[tuple[float, OperatorCommand]] = field(default_factory=list)
    #: where it stopped: the step and the progress the next segment was given (None: between steps)
    stop_step: int | None = None
    stop_progress: Progress | None = None


class _NodeClock:
    """When the silent run entered its current node (step, phase, attempt), from its own events."""

    def __init__(self, resumed: Progress | None) -> None:
        self.node: tuple[int | None, str | None, int] = (None, None, 0)
        self.since_s = 0.0
        self.base_s = 0.0
        #: the node a resumed segment enters already ``done_s`` into (its first entry only)
        self._resumed = resumed
        #: when the latest traverse began (a settle's time counts from it)
        self._trigger_s: float | None = None

    def event(self, e: dict[str, Any]) -> None:
        name, t = e.get("event"), float(e.get("t_s") or 0.0)
        step, phase, attempt = self.node
        if name == "step_entered":
            self._enter((e.get("step"), None, int(e.get("attempt") or 1)), t)
        elif name == "phase_entered":
            self._enter((step, e.get("phase"), attempt), t)
        elif name == "attempt_started":
            self.node = (step, phase, int(e.get("attempt") or attempt))

    def _enter(self, node: tuple[Any, Any, int], t: float) -> None:
        self.node, self.since_s, self.base_s = node, t, 0.0
        r = self._resumed
        if r is not None and node[1] == r.phase:
            self.base_s, self._resumed = r.done_s, None
        elif node[1] == "traverse":
            self._trigger_s = t
        elif node[1] == "settle" and self._trigger_s is not None:
            self.base_s = t - self._trigger_s  # a settle's time counts from the trigger (as resume.py's tracker)

    def reached(self, step: int, progress: Progress, t_s: float, period_s: float) -> bool:
        """In the stopped node, as long as the stopped run had been there."""
        return (self.node[0], self.node[1], self.node[2]) == (step, progress.phase, progress.attempt) and (
            self.base_s + t_s - self.since_s >= progress.done_s - period_s / 2)


def _command(e: dict[str, Any], t0_s: float) -> tuple[float, OperatorCommand] | None:
    t = e.get("t_s")
    if not isinstance(t, int | float):
        return None
    try:
        return float(t) - t0_s, parse_command(e.get("command"), e.get("args"), str(e.get("source", "record")))
    except AiroMissionError:
        return None  # a command the record holds but this version cannot parse: the re-drive goes without it


def _segments(point: ResumePoint) -> list[_Segment]:
    """The run's segments from its events: split at each ``resumed``, each with its commands and end tick."""
    t0 = point.checkpoint.t0_s
    segments = [_Segment(None, point.plan.stopped_ticks)]
    for e in point.events:
        name = e.get("event")
        if name == "resumed":
            stopped = e.get("stopped_ticks", e.get("rows"))
            last = segments[-1]
            last.end_ticks = int(stopped) if isinstance(stopped, int) else last.end_ticks
            last.stop_step, last.stop_progress = e.get("step"), progress_from_record(e.get("progress"))
            segments.append(_Segment(e, point.plan.stopped_ticks))
        elif name == "operator_command":
            command = _command(e, t0)
            if command is not None:
                segments[-1].commands.append(command)
    segments[-1].stop_step, segments[-1].stop_progress = point.plan.step, point.plan.progress
    return segments


def _silent_runner(
    loaded: LoadedMission,
    backend: Backend,
    segment: _Segment,
    tau3_filtered_nm: float | None,
    detector_override: dict[str, dict[str, Any]] | None,
) -> Runner:
    plan = make_plan(loaded, detector_override=detector_override)
    period_s = float(getattr(backend, "period_s", 0.05))
    script = RecordedCommands(segment.commands, period_s)
    e = segment.resumed
    if e is None:
        return Runner(plan, backend, clock=SimClock(), entry=Entry(run_started={}), script=script)  # type: ignore[arg-type]
    step, attempt = int(e["step"]), int(e["attempt"])
    progress = progress_from_record(e.get("progress"))
    entry = Entry(
        trigger=RESUME,
        reason="re-driven",
        t0_s=float(e["t0_s"]),
        entry_odometry_m=float(e["entry_odometry_m"]),
        tick=int(e.get("stopped_ticks", e.get("rows", 0))),
        checkpoint=("resumed", step, attempt),
        tau3_filtered_nm=tau3_filtered_nm,
        progress=progress,
    )
    shifted = ShiftedBackend(backend, FrameShift(0.0, period_s, float(e.get("time_offset_s") or 0.0)))
    return Runner(resumed_plan(plan, step, attempt, progress), shifted, clock=SimClock(), entry=entry,
                  script=script)  # type: ignore[arg-type]


#: how far past its recorded tick a real-time segment's re-drive may go to reach its stop's node (2 s)
_LATE_TICKS = 40


def _until(silent: Runner, segment: _Segment, period_s: float, by_progress: bool) -> Callable[[], bool]:
    """When the re-drive of ``segment`` has reached its stop (the recorded tick, or with ``by_progress`` its node)."""
    end = segment.end_ticks
    step, progress = segment.stop_step, segment.stop_progress
    if not by_progress or step is None or progress is None:
        return lambda: silent.state.tick >= end
    clock = _NodeClock(progress_from_record((segment.resumed or {}).get("progress")))
    silent.subscribe(clock)
    return lambda: (silent.state.tick >= end + _LATE_TICKS
                    or clock.reached(step, progress, silent.ctx.t_s, period_s))


def catch_up(
    loaded: LoadedMission,
    backend: Backend,
    point: ResumePoint,
    *,
    detector_override: dict[str, dict[str, Any]] | None = None,
    by_progress: bool = False,
) -> float | None:
    """Re-drive a fresh simulation silently to where the run stopped; its τ3 filter output (None: not simulated).

    Each recorded segment is re-driven to the tick it stopped at and braked
    there (BRAKE, then the backend's safe stop, as the stopped run did). A
    ResumeError when a re-driven segment ends on its own before its recorded
    stop (the record is not this mission's, seed's or settings' run).

    ``by_progress`` (a record made in real time, ``--emulate``): each segment
    is re-driven to where its stop was *in its node* instead, as long in the
    stopped step, phase and attempt as the record was (at most
    :data:`_LATE_TICKS` past the recorded tick). A real-time run's decisions
    (a window's end, a detection) fall a tick or two off the lockstep
    re-drive's, and after a few of them the tick count alone puts a traverse
    ticks ahead of its trajectory (the joint 12° off: an over-torque).
    """
    if not backend.simulated_time:
        return None
    tau3f: float | None = None
    period_s = float(getattr(backend, "period_s", 0.05))
    for i, segment in enumerate(_segments(point)):
        silent = _silent_runner(loaded, backend, segment, tau3f, detector_override)
        until = _until(silent, segment, period_s, by_progress)
        silent.start()
        end = segment.end_ticks
        silent.run(until=until)
        st = silent.state
        if st.result is None:
            backend.send(BRAKE)  # as the stopped run did (a killed one: as the robot's watchdog would)
            backend.safe_stop()
        elif st.tick + 1 < end:
            raise ResumeError(
                f"re-driving the simulation to where segment {i} stopped (tick {end}) ended first at tick "
                f"{st.tick}, t = {silent.ctx.t_s:.2f} s: {st.result}: {st.reason}; the record is not this "
                "mission's run with these settings"
            )
        tau3f = silent.tau_filter.value
    return tau3f
