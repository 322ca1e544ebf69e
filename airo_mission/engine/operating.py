"""The runner's side of operator commands: take them once per tick, decide, act; holds and jogs.

A part of :class:`~airo_mission.engine.runner.Runner` (a mixin, kept in its
own module so the tick loop stays readable): it writes the runner's
``RunState`` like the rest of the runner and nothing outside the runner
calls it. What each command does and when it is refused:
:mod:`airo_mission.engine.operator`; docs/operating.md for operators.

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
from airo_mission.engine.compiler import OPERATOR_ABORT, OPERATOR_RETRY
from airo_mission.engine.operator import (
    CommandQueue,
    CommandResult,
    OperatorCommand,
    OperatorView,
    availability,
    refusal,
)
from airo_mission.engine.operator_script import OperatorScript
from airo_mission.engine.status import Outcome, Status
from airo_mission.engine.steps.base import ProgressWatch, StepBehaviour
from airo_mission.exit_codes import ExitCode

__all__ = ["Operated", "JOG_SPEED_FRACTION"]

#: A jog drives at this fraction of the mission's speed.
JOG_SPEED_FRACTION = 0.5
#: How close to its target a jog has arrived [m].
JOG_TOLERANCE_M = 0.002


class Operated:
    """Operator commands, holds and jogs for the runner (see the module docstring)."""

    # provided by the Runner
    state: Any
    ctx: Any
    mission: Any
    plan: Any
    _active: Any
    last_command: Command | None
    _begun: bool
    _emit: Callable[[str, dict[str, Any]], None]
    _fire: Callable[[Outcome | None], None]
    _end_abnormally: Callable[[str, str, str, int], None]

    def _init_operator(self, commands: CommandQueue | None, script: OperatorScript | None) -> None:
        self.commands = commands if commands is not None else CommandQueue()
        self.script = script
        self._policy = self.mission.operator
        self._hold_since_s = 0.0
        self._hold_command = Command(Mode.TORQUE, torque_nm=self.mission.control.torque_nm)
        self._jog: tuple[float, float, ProgressWatch] | None = None  # target, direction, stall watch

    # ------------------------------------------------------------- decisions
    def view(self) -> OperatorView:
        """The run as the command decisions see it (also for a live view's key help)."""
        st, active = self.state, self._active
        step = active if isinstance(active, StepBehaviour) else None
        spec = type(step).spec if step is not None else None
        return OperatorView(
            running=self._begun and st.result is None,
            held=st.held,
            jogging=self._jog is not None,
            machine_state=st.machine_state,
            step_kind=step.kind if step is not None else None,
            phase=st.phase,
            can_switch=step.can_switch() if step is not None else False,
            retry_phases=frozenset(src for _, src in spec.retryable) if spec and spec.retry_phase else frozenset(),
            can_retry=bool(active.can_retry()) if active is not None else False,
            allow_skip=frozenset(self._policy.allow_skip),
            distance_m=st.distance_m,
            entry_odometry_m=st.entry_odometry_m,
        )

    def availability(self) -> dict[str, str | None]:
        """Every command's refusal reason now (None: allowed)."""
        return availability(self.view())

    def _take_commands(self, frame: SensorFrame) -> None:
        """The script's due entries and the queue's commands, in that order, each decided and recorded."""
        st = self.state
        due: list[tuple[OperatorCommand, Any]] = []
        if self.script is not None:
            due = [(c, None) for c in self.script.poll(frame.t_s - (st.t0_s or 0.0), frame.odometry_m)]
        if self.commands.pending:
            due.extend(self.commands.drain())
        for command, future in due:
            reason = refusal(command, self.view()) if st.result is None else "the run has ended"
            self._emit("operator_command", {**command.record(), "accepted": reason is None,
                                            "reason": reason or ""})
            if reason is None:
                self._apply(command, frame)
            if future is not None:
                future.set_result(CommandResult(reason is None, reason or ""))

    def _apply(self, command: OperatorCommand, frame: SensorFrame) -> None:
        name, who = command.name, command.source
        active = self._active
        fire = self._fire
        if name == "hold":
            self._start_hold(f"operator hold ({who})")
        elif name == "resume":
            self._end_hold()
        elif name == "brake":
            self._end_abnormally(
                "aborted", "operator_brake", f"emergency stop by the operator ({who})", int(ExitCode.FAILED)
            )
        elif name == "abort":
            self._end_hold()
            fire(Outcome(OPERATOR_ABORT, f"aborted by the operator ({who})", Status.FAILURE))
        elif name == "switch":
            fire(active.switch(self.ctx, who))
        elif name == "retry":
            active.fail(OPERATOR_RETRY, f"retry by the operator ({who})")
            fire(active.outcome)
        elif name == "skip":
            spec = type(active).spec
            fire(Outcome(spec.success, f"skipped by the operator ({who})", Status.SUCCESS, skipped=True))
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
        last = self.last_command
        torque = last.torque_nm if last is not None and last.mode in (Mode.TORQUE, Mode.ANGLE) else None
        self._hold_command = Command(Mode.TORQUE, torque_nm=self.mission.control.torque_nm if torque is None
                                     else torque)
        self._emit("hold_started", {"reason": reason})

    def _end_hold(self) -> None:
        st = self.state
        if not st.held:
            return
        held_s = self.ctx.t_s - self._hold_since_s
        st.held, st.hold_reason = False, ""
        st.held_s += held_s
        if self._active is not None and hasattr(self._active, "shift_time"):
            self._active.shift_time(held_s)
        self._emit("hold_ended", {"held_s": held_s})

    def _confirm(self, what: str) -> None:
        """Hold before a transition the mission wants confirmed (``operator.confirm``)."""
        if what in self._policy.confirm:
            self._start_hold(f"awaiting confirmation: {what} (resume to go on)")

    def _held_command(self, frame: SensorFrame) -> Command:
        """This tick's command while held: wheels stopped with the joint pressing, or a jog."""
        if frame.t_s - self._hold_since_s > self._policy.max_hold_s:  # nobody came: stop here, braked
            limit = self._policy.max_hold_s
            self._end_abnormally("aborted", "hold_timeout", f"held for more than operator.max_hold_s {limit} s "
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
            self._emit("jog_ended", {"target_m": target, "arrived": arrived})
            return self._hold_command
        speed = JOG_SPEED_FRACTION * self.mission.control.speed_mps * direction
        return Command(Mode.TORQUE, torque_nm=self._hold_command.torque_nm, wheel_speed_mps=speed)
