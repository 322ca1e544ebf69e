"""The operator's desk: take commands once per tick, decide them, act through the executor; holds and jogs.

One object the runner owns (no mixin): it reads the run's ``RunState`` and
the executor's active node, decides each command with
:func:`~airo_mission.engine.operator.refusal` on an
:class:`~airo_mission.engine.operator.OperatorView` whose per-command entries
come from the node's pre-emption declaration (engine/preemption.py), and
carries out an accepted one as an edge of the executor's table (or keeps it
pending until the phase ends, where the declaration says so). What each
command does and when it is refused: :mod:`airo_mission.engine.operator`;
docs/operating.md for operators.

A hold stops the wheels with the middle joint still pressing (TORQUE at the
step's τ3d, wheels 0: like an inspection stop) and stops the step: it is not
updated, so its detector keeps its state and its timers do not run (on
resume the step's time anchors move by the hold's length, and the mission
timeout does not count it). Commands still go out every tick, so the robot's
watchdog stays fed; the frames' safety checks go on as always.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from airo_mission.backends.base import BRAKE, Command, Mode, SensorFrame
from airo_mission.engine.compiler import (
    HOLD_TIMEOUT,
    OPERATOR_ABORT,
    OPERATOR_BRAKE,
    OPERATOR_RETRY,
    OPERATOR_SKIP,
)
from airo_mission.engine.context import TickContext
from airo_mission.engine.executor import Executor, Pending
from airo_mission.engine.operator import (
    CommandQueue,
    CommandResult,
    OperatorCommand,
    OperatorView,
    availability,
    refusal,
)
from airo_mission.engine.operator_script import OperatorScript
from airo_mission.engine.preemption import NOW, PREEMPTING, Preempt
from airo_mission.engine.state import RunState
from airo_mission.engine.status import Status
from airo_mission.engine.steps.base import ProgressWatch, StepBehaviour
from airo_mission.exit_codes import ExitCode
from airo_mission.mission.model import Mission

__all__ = ["OperatorDesk", "JOG_SPEED_FRACTION"]

#: A jog drives at this fraction of the mission's speed.
JOG_SPEED_FRACTION = 0.5
#: How close to its target a jog has arrived [m].
JOG_TOLERANCE_M = 0.002


class OperatorDesk:
    """Operator commands, holds and jogs of one run (see the module docstring)."""

    def __init__(
        self, mission: Mission, run: RunState, ctx: TickContext, executor: Executor,
        commands: CommandQueue | None, script: OperatorScript | None,
        last_command: Callable[[], Command | None],
    ) -> None:
        self.mission = mission
        self.state = run
        self.ctx = ctx
        self.executor = executor
        self.commands = commands if commands is not None else CommandQueue()
        self.script = script
        self._last_command = last_command
        self._policy = mission.operator
        self._hold_since_s = 0.0
        self._hold_command = Command(Mode.TORQUE, torque_nm=mission.control.torque_nm)
        self._jog: tuple[float, float, ProgressWatch] | None = None  # target, direction, stall watch
        #: commands taken this tick and not yet decided
        self._due: list[tuple[OperatorCommand, Any]] = []
        #: the first frame has come (nothing is accepted before the mission's first tick)
        self.begun = False
        executor.confirm = self._confirm
        executor.before_end = self.drain_at_end

    # ------------------------------------------------------------- decisions
    def view(self) -> OperatorView:
        """The run as the command decisions see it (also for a live view's key help)."""
        st, active = self.state, self.executor.active
        step = active if isinstance(active, StepBehaviour) else None
        preempt: dict[str, Preempt] = (
            {name: step.preemption(name, st.phase) for name in PREEMPTING} if step is not None
            else dict.fromkeys(PREEMPTING, NOW)
        )
        pending = self.executor.pending
        return OperatorView(
            running=self.begun and st.result is None,
            held=st.held,
            jogging=self._jog is not None,
            machine_state=st.machine_state,
            step_kind=step.kind if step is not None else None,
            phase=st.phase,
            preempt=preempt,
            can_retry=bool(active.can_retry()) if active is not None else False,
            allow_skip=frozenset(self._policy.allow_skip),
            distance_m=st.distance_m,
            entry_odometry_m=st.entry_odometry_m,
            pending=pending.command if pending is not None else None,
        )

    def availability(self) -> dict[str, str | None]:
        """Every command's refusal reason now (None: allowed)."""
        return availability(self.view())

    def take(self, frame: SensorFrame) -> None:
        """The script's due entries and the queue's commands, in that order, each decided and recorded."""
        st = self.state
        due: list[tuple[OperatorCommand, Any]] = []
        if self.script is not None:
            due = [(c, None) for c in self.script.poll(frame.t_s - (st.t0_s or 0.0), frame.odometry_m)]
        if self.commands.pending:
            due.extend(self.commands.drain())
        self._due.extend(due)
        while self._due:  # one by one: a brake among them ends the run, and the end decides the rest
            command, future = self._due.pop(0)
            self.decide(command, future, frame)

    def decide(self, command: OperatorCommand, future: Any, frame: SensorFrame | None) -> None:
        """Decide one command, record it, carry it out; its future gets the decision (never left open)."""
        reason: str | None = "the run ended while deciding it"
        try:
            view = self.view()
            reason = refusal(command, view) if self.state.result is None else "the run has ended"
            how = view.preempt.get(command.name) if reason is None and view.step_kind is not None else None
            note = f"after the {view.phase}: {how.why}" if how is not None and how.deferred else ""
            self.executor.emit("operator_command", {**command.record(), "accepted": reason is None,
                                                    "reason": reason or note})
            if reason is None and frame is not None:
                self._apply(command, frame, how is not None and how.deferred)
        finally:
            if future is not None and not future.done():
                future.set_result(CommandResult(reason is None, reason or ""))

    def drain_at_end(self) -> None:
        """The run is ending: a hold still on ends (its ``hold_ended``, so every start has its end), the queue is
        closed, every command still in it decided (refused) and recorded."""
        self._end_hold()
        rest, self._due = [*self._due, *self.commands.close()], []
        for command, future in rest:
            self.decide(command, future, None)

    def _apply(self, command: OperatorCommand, frame: SensorFrame, deferred: bool) -> None:
        name, who = command.name, command.source
        ex = self.executor
        if name == "hold":
            self._start_hold(f"operator hold ({who})")
        elif name == "resume":
            self._end_hold()
        elif name == "brake":
            ex.stop(OPERATOR_BRAKE, "operator_brake", f"emergency stop by the operator ({who})", int(ExitCode.FAILED))
        elif name in ("abort", "retry", "skip"):
            self._end_hold()
            edge, reason, skipped = {
                "abort": (OPERATOR_ABORT, f"aborted by the operator ({who})", False),
                "retry": (OPERATOR_RETRY, f"retry by the operator ({who})", False),
                "skip": (OPERATOR_SKIP, f"skipped by the operator ({who})", True),
            }[name]
            if deferred:
                ex.defer(Pending(edge, reason, name, skipped))
            else:
                ex.transition(edge, reason, status=Status.SUCCESS if skipped else Status.FAILURE, skipped=skipped)
        elif name == "switch":
            step = ex.active
            outcome = step.switch(self.ctx, who) if isinstance(step, StepBehaviour) else None
            if outcome is not None:
                ex.transition(outcome.event, outcome.reason, status=outcome.status)
        elif name == "jog":
            d = command.args["distance_m"]
            watch = ProgressWatch(min_m=0.002, direction=1.0 if d > 0 else -1.0)
            watch.reset(frame.t_s, frame.odometry_m)
            self._jog = (frame.odometry_m + d, 1.0 if d > 0 else -1.0, watch)
            self.state.jogging = True

    # ------------------------------------------------------------- holds and jogs
    def _start_hold(self, reason: str) -> None:
        st = self.state
        st.held, st.hold_reason = True, reason
        self._hold_since_s = self.ctx.t_s
        last = self._last_command()
        torque = last.torque_nm if last is not None and last.mode in (Mode.TORQUE, Mode.ANGLE) else None
        self._hold_command = Command(Mode.TORQUE, torque_nm=self.mission.control.torque_nm if torque is None
                                     else torque)
        self.executor.emit("hold_started", {"reason": reason})

    def _end_hold(self) -> None:
        st = self.state
        if not st.held:
            return
        held_s = self.ctx.t_s - self._hold_since_s
        st.held, st.hold_reason = False, ""
        st.held_s += held_s
        active = self.executor.active
        if active is not None and hasattr(active, "shift_time"):
            active.shift_time(held_s)
        self.executor.emit("hold_ended", {"held_s": held_s})

    def _confirm(self, what: str) -> None:
        """Hold before a transition the mission wants confirmed (``operator.confirm``)."""
        if what in self._policy.confirm:
            self._start_hold(f"awaiting confirmation: {what} (resume to go on)")

    def held_command(self, frame: SensorFrame) -> Command:
        """This tick's command while held: wheels stopped with the joint pressing, or a jog."""
        if frame.t_s - self._hold_since_s > self._policy.max_hold_s:  # nobody came: stop here, braked
            limit = self._policy.max_hold_s
            self.executor.stop(HOLD_TIMEOUT, "hold_timeout", f"held for more than operator.max_hold_s {limit} s "
                               f"({self.state.hold_reason})", int(ExitCode.FAILED))
            return BRAKE
        if self._jog is None:
            return self._hold_command
        target, direction, watch = self._jog
        odo = frame.odometry_m
        arrived = (target - odo) * direction <= JOG_TOLERANCE_M
        stalled = not arrived and watch.stalled(frame.t_s, odo)
        if arrived or stalled:
            self._jog = None
            self.state.jogging = False
            self.executor.emit("jog_ended", {"target_m": target, "arrived": arrived})
            return self._hold_command
        speed = JOG_SPEED_FRACTION * self.mission.control.speed_mps * direction
        return Command(Mode.TORQUE, torque_nm=self._hold_command.torque_nm, wheel_speed_mps=speed)
