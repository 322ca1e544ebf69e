"""The one owner of a run's lifecycle: its transition table and the one ``transition(edge, reason)``.

Every change of a run — a step's own outcome (``junction_detected``,
``missed_junction`` …), the mission timeout, the operator's ``abort`` /
``retry`` / ``skip`` / ``brake``, a hold timeout, a fault, a signal — is an
edge of one table compiled from the mission (engine/compiler.py, the same
data ``airo-mission graph`` draws), and goes through :meth:`Executor.transition`,
which always, in this order (ROS 2's managed-node table, py_trees'
``terminate`` on pre-emption):

1. for a stop (fault, signal, brake, hold timeout): BRAKE and the backend's
   safe stop, before anything is recorded;
2. terminates what is left, innermost first: the phase (``phase_ended``), the
   attempt and the step (``StepBehaviour.terminate`` → ``attempt_ended``,
   ``step_ended``), each with the edge's reason;
3. records the edge (``transition``);
4. enters the destination: a step (``step_entered``, its attempt, its first
   phase), a phase of the same step, the ``aborting`` return, or a final state
   (``run_ended``).

A trigger that has no edge from the current state is a bug (``TransitionError``,
a fault). Nothing else sets a state. An operator command that a phase takes
only after its own end (engine/preemption.py: the T-branch traverse) waits in
:attr:`Executor.pending` and fires from wherever the step is when the phase
ends. The ``transitions`` library only draws the diagram (engine/machine.py):
a lookup in a dict here costs a few µs, a ``transitions`` trigger ~130 µs, and
the library's own exit callbacks are not run on ``set_state`` (docs/engine.md,
"The executor").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from airo_mission.backends.base import BRAKE, Backend, Command, SensorFrame
from airo_mission.engine.abort_return import AbortReturn
from airo_mission.engine.clock import utc_now
from airo_mission.engine.compiler import (
    CAN_RETRY,
    FAULT,
    FINAL_STATES,
    HOLD_TIMEOUT,
    INTERRUPT,
    MISSION_TIMEOUT,
    OPERATOR_BRAKE,
    OPERATOR_RETRY,
    OPERATOR_SKIP,
    MachineSpec,
)
from airo_mission.engine.context import TickContext
from airo_mission.engine.state import RunState
from airo_mission.engine.status import Outcome, Status
from airo_mission.engine.steps.base import StepBehaviour
from airo_mission.exit_codes import for_result

__all__ = ["Executor", "TransitionTable", "TransitionError", "Pending", "STOP_EDGES"]

#: Edges that stop the robot where it is: BRAKE first, then the record (edge → result, event name).
STOP_EDGES: dict[str, tuple[str, str]] = {
    FAULT: ("faulted", "fault"),
    INTERRUPT: ("interrupted", "interrupted"),
    OPERATOR_BRAKE: ("aborted", "operator_brake"),
    HOLD_TIMEOUT: ("aborted", "hold_timeout"),
}


class TransitionError(RuntimeError):
    """A trigger with no edge from the current state: the table and the code disagree (a bug)."""


class TransitionTable:
    """``(source state, trigger)`` → the destinations to try in order, each with its guard (None or can_retry)."""

    def __init__(self, spec: MachineSpec) -> None:
        self._edges: dict[tuple[str, str], list[tuple[str, bool]]] = {}
        for t in spec.transitions:
            guarded = CAN_RETRY in (t.get("conditions") or ())
            self._edges.setdefault((t["source"], t["trigger"]), []).append((t["dest"], guarded))
        #: compound state → its first phase
        self.initial: dict[str, str] = {
            s["name"]: f"{s['name']}_{s['initial']}" for s in spec.states if isinstance(s, dict) and "initial" in s
        }

    def dest(self, state: str, trigger: str, can_retry: bool) -> str | None:
        """Where ``trigger`` leads from ``state`` (a phase's own edges first, then its step's)."""
        sources = (state, state.split("_", 1)[0]) if state.startswith("step") and "_" in state else (state,)
        for source in sources:
            for dest, guarded in self._edges.get((source, trigger), ()):
                if not guarded or can_retry:
                    return dest
        return None

    def triggers(self) -> set[str]:
        return {trigger for _source, trigger in self._edges}


def _parse(state: str) -> tuple[int | None, str | None]:
    """``step3_approach`` → (3, "approach"); ``step2`` → (2, None); anything else → (None, None)."""
    if not state.startswith("step"):
        return None, None
    head, _, phase = state.partition("_")
    return (int(head[4:]), phase or None) if head[4:].isdigit() else (None, None)


@dataclass(frozen=True)
class Pending:
    """An accepted operator command waiting for its phase's end: the edge, its reason, the command."""

    edge: str
    reason: str
    command: str
    skipped: bool = False


class Executor:
    """The run's lifecycle (see the module docstring); the runner ticks, the executor decides."""

    def __init__(
        self,
        spec: MachineSpec,
        steps: list[StepBehaviour],
        kinds: list[str],
        abort_return: AbortReturn,
        backend: Backend,
        state: RunState,
        ctx: TickContext,
        emit: Callable[[str, dict[str, Any]], None],
        *,
        send: Callable[[Command], None] | None = None,
        started_s: dict[int, float] | None = None,
    ) -> None:
        self.table = TransitionTable(spec)
        self.steps, self.kinds = steps, kinds
        self.abort_return = abort_return
        self.backend = backend
        #: sends a command (the runner's: it remembers the last one sent)
        self.send: Callable[[Command], None] = send or backend.send
        self.run = state
        self.ctx = ctx
        self.emit = emit
        #: the current state's name (``step1_approach``); ``runner.model.state`` for callers of the old API
        self.state = spec.initial
        #: the node being ticked: a step, the ``aborting`` return, or None (idle or final)
        self.active: StepBehaviour | AbortReturn | None = None
        self.pending: Pending | None = None
        #: called when a state the mission may want confirmed is entered (``return``, ``retry``)
        self.confirm: Callable[[str], None] = lambda what: None
        #: called just before ``run_ended`` is recorded (the operator's queue is drained and decided there)
        self.before_end: Callable[[], None] = lambda: None
        #: True while a stop is being recorded (a broken observer must not stop the rest)
        self.ending = False
        self._started_s = dict(started_s or {})
        self._open_step: int | None = None
        self._open_phase: str | None = None

    # ------------------------------------------------------------- the tick
    def update(self, frame: SensorFrame) -> tuple[Status, Command]:
        """Tick the active node (non-blocking): its status and this tick's command."""
        assert self.active is not None
        return self.active.update(frame, self.ctx)

    def settle(self, status: Status, run_time_s: float, timeout_s: float) -> None:
        """After the tick's row: a node that ended takes its edge; else the mission timeout may fire."""
        active = self.active
        if status is not Status.RUNNING and active is not None:
            outcome = active.outcome
            if outcome is None:
                raise TransitionError(f"state {self.state} ended without an outcome")
            pending = self.pending
            if pending is not None and self._open_phase is not None and self._leaves_phase(outcome):
                self.pending = None  # the phase has finished: the operator's command takes its place
                self._fire_pending(pending, outcome)
            else:
                self.transition(outcome.event, outcome.reason, status=outcome.status, skipped=outcome.skipped)
        elif run_time_s > timeout_s:
            self.transition(MISSION_TIMEOUT, f"mission_timeout_s {timeout_s} s exceeded")
        self._apply_pending()

    def _leaves_phase(self, outcome: Outcome) -> bool:
        return outcome.status is Status.SUCCESS

    def _fire_pending(self, pending: Pending, outcome: Outcome) -> None:
        if self.table.dest(self.state, pending.edge, self.can_retry()) is None:  # e.g. no attempt left by now
            self.emit("operator_command_dropped", {"command": pending.command,
                                                   "reason": f"no {pending.command} from {self.state} any more"})
            self.transition(outcome.event, outcome.reason, status=outcome.status, skipped=outcome.skipped)
            return
        reason = f"{pending.reason}, after the {self._open_phase} ended ({outcome.event}: {outcome.reason})"
        self.emit("phase_ended", {"step": self._open_step, "phase": self._open_phase, "trigger": outcome.event,
                                  "reason": outcome.reason})
        self._open_phase = None
        status = Status.SUCCESS if pending.skipped else Status.FAILURE
        self.transition(pending.edge, reason, status=status, skipped=pending.skipped)

    def _apply_pending(self) -> None:
        """A deferred command whose phase is over: fire it where it is allowed now, drop it where not."""
        pending, step = self.pending, self.active
        if pending is None:
            return
        if not isinstance(step, StepBehaviour) or self.run.result is not None:
            self.pending = None
            self.emit("operator_command_dropped", {"command": pending.command, "reason": "the step ended first"})
            return
        how = step.preemption(pending.command, self._open_phase)
        if how.deferred:
            return
        self.pending = None
        if how.refused or self.table.dest(self.state, pending.edge, self.can_retry()) is None:
            self.emit("operator_command_dropped", {"command": pending.command,
                                                   "reason": how.why or f"no {pending.command} from {self.state}"})
        else:
            self.transition(pending.edge, pending.reason, status=Status.SUCCESS if pending.skipped else Status.FAILURE,
                            skipped=pending.skipped)

    def defer(self, pending: Pending) -> None:
        self.pending = pending

    # ------------------------------------------------------------- the one transition
    def can_retry(self) -> bool:
        active = self.active
        return active is not None and bool(active.can_retry())

    def transition(
        self, edge: str, reason: str, *, status: Status = Status.FAILURE, skipped: bool = False, kind: str = "",
    ) -> None:
        """Take ``edge`` from the current state: (brake) → terminate innermost first → record → enter."""
        source = self.state
        dest = self.table.dest(source, edge, self.can_retry())
        if dest is None:
            raise TransitionError(f"no edge '{edge}' from state {source}")
        dest = self.table.initial.get(dest, dest)  # a step with phases is entered at its first phase
        stop = STOP_EDGES.get(edge)
        if stop is not None:
            self.ending = True
            self._safe_stop()  # the brake goes out before anything is recorded
        index, step = self._open_step, self.active if isinstance(self.active, StepBehaviour) else None
        attempt_before = step.attempt if step is not None else 0
        if edge == OPERATOR_RETRY and step is not None:
            step.fail(edge, reason)  # the step's own record of why the attempt ended (its retry event says it)
        self._record_cause(edge, reason, status, kind, source, stop, attempt_before)
        dest_index, dest_phase = _parse(dest)
        leaving_step = index is not None and dest_index != index
        self._terminate(Outcome(edge, reason, status, skipped), leaving_step, stop, kind)
        self.state = self.run.machine_state = dest
        self.emit("transition", {"trigger": kind or edge, "from": source, "to": dest, "reason": reason})
        resumable = step if stop is None else None
        if resumable is not None and leaving_step:
            self._checkpoint_done(resumable, edge)  # before the next step (or run_ended)
        self._enter(dest, dest_index, dest_phase, leaving_step or index is None, stop)
        if resumable is not None and not leaving_step:
            self._checkpoint_retry(resumable, attempt_before)

    def _record_cause(self, edge: str, reason: str, status: Status, kind: str, source: str,
                      stop: tuple[str, str] | None, attempt: int) -> None:
        """The event that says why: ``fault`` / ``interrupted`` / ``operator_brake`` / ``hold_timeout``, or the failure's own."""
        if stop is not None:
            self.emit(stop[1], {"kind": kind or edge, "state": source, "reason": reason})
        elif status is Status.FAILURE:
            data: dict[str, Any] = {"state": source, "reason": reason}
            if self._open_step is not None:
                data.update(step=self._open_step, attempt=attempt)
            self.emit(edge, data)

    def _terminate(self, outcome: Outcome, leaving_step: bool, stop: tuple[str, str] | None, kind: str) -> None:
        """End the open phase, then (leaving it) the attempt and the step, each recorded once."""
        index = self._open_step
        if self._open_phase is not None and index is not None:
            self.emit("phase_ended", {"step": index, "phase": self._open_phase, "trigger": outcome.event,
                                      "reason": outcome.reason})
            self._open_phase = None
        if not leaving_step or index is None:
            return
        step = self.steps[index]
        self._open_step = None
        if stop is not None:
            result, why = stop[0], f"{kind or outcome.event}: {outcome.reason}"
            step.terminate(self.ctx, outcome)
        else:
            step.terminate(self.ctx, outcome)
            result, why, exhausted = step.ending(outcome)
            if exhausted:
                self.emit("retries_exhausted", {"step": index, "attempts": step.attempt, "reason": why})
        if result != "completed" and not self.run.reason:
            self.run.reason = f"step {index} ({self.kinds[index]}): {why}"
        self.emit("step_ended", {"step": index, "kind": self.kinds[index], "result": result, "reason": why,
                                 "attempts": step.attempt})
        self.run.step = self.run.phase = None
        self.active = None

    def _enter(self, dest: str, index: int | None, phase: str | None, new_step: bool,
               stop: tuple[str, str] | None) -> None:
        if index is not None:
            if new_step:
                self._enter_step(index)
            if phase is not None:
                self._enter_phase(index, phase)
            return
        self.active = None
        if dest == "aborting":
            self.active = self.abort_return
            self.abort_return.enter(self.ctx)
            self.confirm("return")
        elif dest in FINAL_STATES:
            self._finish(dest, stop)

    def _enter_step(self, index: int) -> None:
        step = self.steps[index]
        self.active = step
        run = self.run
        run.step, run.phase = index, None
        self._open_step = index
        attempt = step._resume_attempt or 1
        run.attempt = attempt
        self.emit("step_entered", {"step": index, "kind": self.kinds[index], "attempt": attempt,
                                   "started_s": self._started_s.pop(index, self.ctx.t_s)})
        step.enter(self.ctx)
        run.attempt = step.attempt
        if step.kind == "return":
            self.confirm("return")

    def _enter_phase(self, index: int, phase: str) -> None:
        step = self.steps[index]
        step.enter_phase(phase, self.ctx)
        self.run.phase, self.run.attempt = phase, step.attempt
        self._open_phase = phase
        self.emit("phase_entered", {"step": index, "phase": phase})
        if phase == type(step).spec.retry_phase:
            self.confirm("retry")

    def _checkpoint_done(self, step: StepBehaviour, edge: str) -> None:
        """A step done or skipped: the run can resume at the next one."""
        if edge in (type(step).spec.success, OPERATOR_SKIP):
            self.checkpoint("step_completed", step.index + 1, 1)

    def _checkpoint_retry(self, step: StepBehaviour, attempt_before: int) -> None:
        """A retry's new attempt has started: the run can resume at it."""
        if step.attempt > attempt_before:
            self.checkpoint("retry", step.index, step.attempt)
        elif self.run.phase is not None and self.run.phase == type(step).spec.retry_phase:
            # the failed attempt is on record before the back-off moves: a stop there cannot refill the budget
            self.checkpoint("backoff", step.index, step.attempt)

    def checkpoint(self, reason: str, resume_step: int, attempt: int) -> None:
        """A moment a run can be resumed from; the session's checkpointer writes the file."""
        run = self.run
        run.checkpoint_seq += 1
        data: dict[str, Any] = {"seq": run.checkpoint_seq, "reason": reason, "resume_step": resume_step,
                                "resume_attempt": attempt, "tick": run.tick}
        step = self.active
        if isinstance(step, StepBehaviour) and step.index == resume_step:
            state = step.resume_state()  # what the attempt decided so far: a resume goes on with it
            if state is not None:
                data["step_state"] = state
        self.emit("checkpoint", data)

    # ------------------------------------------------------------- ends
    def _safe_stop(self) -> None:
        """BRAKE now, then the backend's own safe stop; best effort, never raises."""
        try:
            self.send(BRAKE)
        except Exception as exc:  # noqa: BLE001 - already stopping; record and go on
            self.emit("brake_send_failed", {"error": f"{type(exc).__name__}: {exc}"})
        try:
            self.backend.safe_stop()
        except Exception as exc:  # noqa: BLE001
            self.emit("safe_stop_failed", {"error": f"{type(exc).__name__}: {exc}"})

    def _finish(self, dest: str, stop: tuple[str, str] | None) -> None:
        """A final state: the run's result, BRAKE once (a normal end), ``run_ended``."""
        run = self.run
        self.pending = None
        if stop is not None:
            run.result = dest
        elif dest == "completed":
            run.result, run.reason = "completed", f"all {len(self.steps)} steps completed"
        else:
            run.result, run.reason = "aborted", run.reason or "aborted"
        if stop is None:
            try:
                self.send(BRAKE)  # rest safely with the joint held and wheels braked
            except Exception:  # noqa: BLE001 - the run has ended; the robot's watchdog is the backstop
                pass
        if run.exit_code is None:
            run.exit_code = int(for_result(run.result))
        try:
            self.before_end()
        except Exception:  # noqa: BLE001 - the run's end is recorded whatever happens to the last commands
            if stop is None:
                raise
        self.emit("run_ended", {"result": run.result, "reason": run.reason, "exit_code": run.exit_code,
                                "final_state": self.state, "ticks": run.tick, "ended_utc": utc_now()})

    def stop(self, edge: str, kind: str, reason: str, exit_code: int) -> None:
        """End the run here on a stop edge (fault, interrupt, brake, hold timeout), braked first."""
        run = self.run
        if run.result is not None:
            return
        run.reason, run.exit_code = f"{kind}: {reason}", exit_code
        self.transition(edge, reason, kind=kind)

