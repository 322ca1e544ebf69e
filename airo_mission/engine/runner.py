"""The runner: one tick = read frame → safety checks → active step update → send → row → trigger.

The runner only ticks. It owns one :class:`~airo_mission.engine.state.RunState`
and tells its observers (recorder, summary reducer, checkpointer, live views:
the session registers them) every telemetry row and every event; nobody else
touches its internals. Triggers fire only when a state ends (a step's Status
is not RUNNING), never per tick. Faults are exceptions (sensor checks,
backend errors, bugs, a recorder that cannot write): BRAKE goes out first,
then the run ends ``faulted``; a stop request (Ctrl-C / SIGTERM) ends it
``interrupted``. How the run begins is an :class:`Entry` the session hands in.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from typing import Any

from airo_mission.backends.base import BRAKE, Backend, Command, Mode, SensorFrame
from airo_mission.control.filters import RCFilter
from airo_mission.engine.abort_return import AbortReturn
from airo_mission.engine.clock import Clock, SimClock, WallClock, utc_now
from airo_mission.engine.compiler import MISSION_TIMEOUT
from airo_mission.engine.context import TickContext
from airo_mission.engine.entry import Entry
from airo_mission.engine.machine import build_machine
from airo_mission.engine.operating import Operated
from airo_mission.engine.operator import CommandQueue
from airo_mission.engine.operator_script import OperatorScript
from airo_mission.engine.plan import Plan
from airo_mission.engine.safety import FaultKind, SafetyMonitor, classify_fault
from airo_mission.engine.signals import StopRequest
from airo_mission.engine.state import RunState
from airo_mission.engine.status import RUNNING, Outcome, Status
from airo_mission.engine.stopping import Stopping
from airo_mission.errors import BackendError
from airo_mission.exit_codes import for_result
from airo_mission.robot.sensing import SensingChain
from airo_mission.telemetry.recorder import json_safe
from airo_mission.telemetry.rows import TelemetryRow

__all__ = ["Runner"]

#: ``Mode`` → its name for the row's ``mode`` column (an enum's ``.name`` is a property: 0.3 µs a tick)
_MODE_NAMES: dict[Mode, str] = {m: m.name for m in Mode}
#: builds a TelemetryRow from a tuple of its fields in order, without the NamedTuple's Python-level __new__
_new_row = tuple.__new__


class Runner(Operated, Stopping):
    """Drives one mission on one backend. ``tick()`` is one step; ``run()`` loops on the clock."""

    def __init__(
        self,
        plan: Plan,
        backend: Backend,
        *,
        clock: Clock | None = None,
        observers: Iterable[Any] = (),
        stop: StopRequest | None = None,
        entry: Entry | None = None,
        commands: CommandQueue | None = None,
        script: OperatorScript | None = None,
    ) -> None:
        self.plan = plan
        mission = self.mission = plan.loaded.mission
        self.backend = backend
        self.period_s = float(getattr(backend, "period_s", 0.05))
        self.clock = clock or (SimClock() if backend.simulated_time else WallClock())
        self.stop = stop or StopRequest()
        self._timeout_s = mission.safety.mission_timeout_s  # read every tick: one attribute, not three
        self.entry = entry or Entry()
        self._stamp = self.entry.stamp()  # run_id and segment on every event record
        self.steps = plan.steps
        self.state = RunState(tick=self.entry.tick, checkpoint_seq=self.entry.checkpoint_seq)
        self._event_sinks: list[Callable[[dict[str, Any]], None]] = []
        self._row_sinks: list[Callable[[TelemetryRow], None]] = []
        for observer in observers:
            self.subscribe(observer)
        self.ctx = TickContext(emit=self._emit)
        self.safety = SafetyMonitor(mission.safety, plan.loaded.robot, noisy_sensors=backend.noisy_sensors)
        self.sensing = SensingChain(plan.loaded.robot)
        self.tau_filter = RCFilter(mission.control.torque_filter_cutoff_hz, self.period_s)
        if self.entry.tau3_filtered_nm is not None:
            self.tau_filter.update(self.entry.tau3_filtered_nm)
        self.abort_return = AbortReturn(mission.control.torque_nm, mission.control.speed_mps)
        self.machine, self.model = build_machine(plan.spec, self)
        self._active: Any = None
        self._outcome: Outcome | None = None
        self._machine_error: BaseException | None = None
        self._begun = False
        self._opened = False
        self._ending = False
        self.wall_start_s = 0.0
        self.last_command: Command | None = None
        self.last_row: TelemetryRow | None = None
        self._init_operator(commands, script)

    def subscribe(self, observer: Any) -> None:
        """Send ``observer`` this run's events (``event(record)``) and rows (``row(row)``) from now on."""
        if hasattr(observer, "event"):
            self._event_sinks.append(observer.event)
        if hasattr(observer, "row"):
            self._row_sinks.append(observer.row)

    # ------------------------------------------------------------- events
    def _emit(self, name: str, data: dict[str, Any]) -> None:
        """One event at this tick's time and place, JSON-safe, to every observer."""
        record = json_safe({"t_s": self.ctx.t_s, "distance_m": self.ctx.odometry_m, "event": name, **data,
                            **self._stamp})
        for sink in self._event_sinks:
            try:
                sink(record)
            except Exception:  # noqa: BLE001 - ending after a fault, a broken observer must not stop the rest
                if not self._ending:
                    raise

    def _checkpoint(self, reason: str, resume_step: int, attempt: int) -> None:
        """A moment a run can be resumed from; the session's checkpointer writes the file."""
        st = self.state
        st.checkpoint_seq += 1
        data = {"seq": st.checkpoint_seq, "reason": reason, "resume_step": resume_step, "resume_attempt": attempt}
        self._emit("checkpoint", {**data, "tick": st.tick})

    # ------------------------------------------------------------- machine hooks
    def enter_step(self, index: int, event: Any) -> None:
        step = self.steps[index]
        self._active = step
        st = self.state
        st.step, st.phase = index, None
        step.enter(self.ctx)
        st.attempt = step.attempt
        self._emit(
            "step_entered",
            {"step": index, "kind": self.plan.kinds[index], "attempt": step.attempt,
             "started_s": self.entry.started_s.pop(index, self.ctx.t_s)},
        )
        if step.kind == "return":
            self._confirm("return")

    def exit_step(self, index: int, event: Any) -> None:
        step = self.steps[index]
        outcome = self._outcome or Outcome("", "", Status.FAILURE)
        step.exit(self.ctx, outcome.status)
        kind = self.plan.kinds[index]
        result, reason, exhausted = step.ending(outcome)
        if exhausted:
            self._emit("retries_exhausted", {"step": index, "attempts": step.attempt, "reason": reason})
        if result != "completed" and not self.state.reason:
            self.state.reason = f"step {index} ({kind}): {reason}"
        self._emit("step_ended", {"step": index, "kind": kind, "result": result, "reason": reason,
                                  "attempts": step.attempt})
        self.state.step = self.state.phase = None

    def enter_phase(self, index: int, phase: str, event: Any) -> None:
        step = self.steps[index]
        step.enter_phase(phase, self.ctx)
        self.state.phase, self.state.attempt = phase, step.attempt
        self._emit("phase_entered", {"step": index, "phase": phase})
        if phase == type(step).spec.retry_phase:
            self._confirm("retry")

    def enter_special(self, name: str, event: Any) -> None:
        self._active = self.abort_return if name == "aborting" else None
        if self._active is not None:
            self._active.enter(self.ctx)
            self._confirm("return")

    def can_retry(self, event: Any) -> bool:
        return self._active is not None and bool(self._active.can_retry())

    def machine_exception(self, event: Any) -> None:
        err = getattr(event, "error", None)
        if err is not None and not isinstance(err, Exception):
            raise err  # KeyboardInterrupt / SystemExit are not faults to swallow
        self._machine_error = err

    # ------------------------------------------------------------- lifecycle
    def start(self) -> None:
        """Open the backend and record the start (idempotent)."""
        if self._opened:
            return
        self.wall_start_s = time.perf_counter()
        if self.entry.run_started is not None:  # recorded even when the backend then fails to open
            self._emit("run_started", self.entry.run_started)
        self._opened = True
        self.backend.open()

    def tick(self) -> bool:
        """One control period. Returns True while the mission is still running.

        Raises the fault exceptions (SensorCheckFault, BackendError, OSError
        from a recorder, ...); ``run()`` turns them into a braked, recorded fault.
        """
        st = self.state
        if st.result is not None:
            return False  # already ended; never command a stopped robot again
        try:
            frame: SensorFrame = self.backend.read()
        except BackendError as exc:
            return self._frameless_tick(exc)
        ctx = self.ctx
        p1, p2, odo = frame.psi1_deg, frame.psi2_deg, frame.odometry_m
        theta3in, theta3, tau3 = self.sensing.derive(p1, p2)  # eqs (1)-(4)
        ctx.t_s = st.t_s = frame.t_s
        ctx.odometry_m = st.distance_m = odo
        ctx.theta3in_deg, ctx.theta3_deg, ctx.tau3_nm = theta3in, theta3, tau3
        self.safety.check(frame, self.clock.now(), tau3)
        if st.frameless_ticks:
            self._emit("frames_resumed", {"ticks_without_frame": st.frameless_ticks})
            st.frameless_ticks = 0
        tau3f = self.tau_filter.update(tau3) if math.isfinite(tau3) else tau3
        ctx.tau3_filtered_nm = tau3f
        if not self._begun:
            self._begin(frame)
        if self.commands.pending or self.script is not None:
            self._take_commands(frame)  # operating.py; a brake ends the run here
            if st.result is not None:
                return False
        active = self._active
        if active is None:  # a final state
            self._finish_from_state()
            return False
        if st.held:
            status, command = RUNNING, self._held_command(frame)
            if st.result is not None:
                return False
        else:
            status, command = active.update(frame, ctx)
        self.backend.send(command)
        self.last_command = command
        # tuple.__new__ straight into the NamedTuple (its generated __new__ costs 0.5 µs a tick), in
        # TelemetryRow's field order, which the golden run (tests/test_telemetry_golden.py) checks column by column
        row = _new_row(TelemetryRow, (
            frame.t_s,  # t_s
            self.model.state,  # state
            _MODE_NAMES[command.mode],  # mode
            p1,  # psi1_deg
            p2,  # psi2_deg
            theta3in,  # theta3in_deg
            theta3,  # theta3_deg
            tau3,  # tau3_nm
            tau3f,  # tau3_filtered_nm
            ctx.delta_psi2_deg,  # delta_psi2_deg
            command.torque_nm,  # tau3d_nm
            command.angle_deg,  # theta3d_deg
            odo,  # odometry_m
            frame.wheel_speed_mps,  # speed_mps
            ctx.detector_statistic,  # detector_statistic
        ))
        for sink in self._row_sinks:
            sink(row)
        self.last_row = row
        st.tick += 1
        if status is not RUNNING:
            self._fire(active.outcome)
        elif frame.t_s - (st.t0_s or 0.0) - st.held_s > self._timeout_s:
            limit = self._timeout_s
            self._fire(Outcome(MISSION_TIMEOUT, f"mission_timeout_s {limit} s exceeded", Status.FAILURE))
        if self._active is None:
            self._finish_from_state()
            return False
        return True

    def _frameless_tick(self, error: BackendError) -> bool:
        """A tick whose read() failed: tolerated until ``sensor_timeout_s`` (docs/engine.md, "Faults").

        The step is not updated (it must not act on old data); the last
        command goes out again and the last row is repeated.
        """
        st, row, command = self.state, self.last_row, self.last_command
        if row is None or command is None:
            raise error
        self.safety.check_no_frame(self.clock.now(), str(error))
        if st.frameless_ticks == 0:
            self._emit("frames_lost", {"error": str(error)})
        st.frameless_ticks += 1
        try:
            self.backend.send(command)
        except BackendError as exc:
            self._emit("command_resend_failed", {"error": str(exc)})
        for sink in self._row_sinks:
            sink(row)
        st.tick += 1
        return True

    def _begin(self, frame: SensorFrame) -> None:
        """The first frame: into step 0, or for a resumed run into the checkpoint's step."""
        self._begun = True
        e, st = self.entry, self.state
        st.t0_s = e.t0_s if e.t0_s is not None else frame.t_s
        st.entry_odometry_m = e.entry_odometry_m if e.entry_odometry_m is not None else frame.odometry_m
        self.ctx.entry_odometry_m = st.entry_odometry_m
        if e.event is not None:
            self._emit(e.event, e.event_data() if e.event_data is not None else {})
        else:
            self._emit("mission_started", {"entry_odometry_m": st.entry_odometry_m})
        self._fire(Outcome(e.trigger, e.reason))
        self._checkpoint(*e.checkpoint)

    def _fire(self, outcome: Outcome | None) -> None:
        if outcome is None:
            raise RuntimeError(f"state {self.model.state} ended without an outcome")
        st = self.state
        source, index = self.model.state, st.step
        step = self.steps[index] if index is not None else None
        attempt_before = step.attempt if step is not None else 0
        if outcome.status is Status.FAILURE:
            data: dict[str, Any] = {"state": source, "reason": outcome.reason}
            if index is not None:
                data.update(step=index, attempt=attempt_before)
            self._emit(outcome.event, data)
        if index is not None and st.phase is not None:
            self._emit("phase_ended", {"step": index, "phase": st.phase, "trigger": outcome.event,
                                       "reason": outcome.reason})
        self._outcome = outcome
        try:
            self.model.trigger(outcome.event)
        finally:
            self._outcome = None
        if self._machine_error is not None:
            err, self._machine_error = self._machine_error, None
            raise err
        dest = st.machine_state = self.model.state
        self._emit("transition", {"trigger": outcome.event, "from": source, "to": dest, "reason": outcome.reason})
        if index is None or step is None:
            return
        if st.step != index:  # the step ended
            if outcome.event == type(step).spec.success:
                self._checkpoint("step_completed", index + 1, 1)
        elif step.attempt > attempt_before:
            self._checkpoint("retry", index, step.attempt)
        elif st.phase is not None and st.phase == type(step).spec.retry_phase:
            # the failed attempt is on record before the back-off moves: a stop there cannot refill the budget
            self._checkpoint("backoff", index, step.attempt)

    def _finish_from_state(self) -> None:
        st = self.state
        state = self.model.state
        if state == "completed":
            st.result, st.reason = "completed", f"all {len(self.steps)} steps completed"
        else:
            st.result, st.reason = "aborted", st.reason or "aborted"
        st.exit_code = int(for_result(st.result))
        try:
            self.backend.send(BRAKE)  # rest safely with the joint held and wheels braked
            self.last_command = BRAKE
        except BackendError:
            pass
        self._emit_run_ended()

    def _emit_run_ended(self) -> None:
        st = self.state
        self._emit(
            "run_ended",
            {"result": st.result, "reason": st.reason, "exit_code": st.exit_code, "final_state": self.model.state,
             "ticks": st.tick, "ended_utc": utc_now()},
        )

    # ------------------------------------------------------------- the loop
    def run(self, until: Callable[[], bool] | None = None, idle: Callable[[float], None] | None = None) -> None:
        """Tick on the clock's drift-free schedule until a final state (or until ``until()`` holds).

        Every fault ends the run braked and recorded (``state.result``); the
        backend stays open (the session closes it). ``idle(next_tick_s)`` is
        called between ticks, before the sleep, with the clock time of the
        next tick: a live view draws there, in the tick loop's own thread.
        """
        st = self.state
        try:
            self.start()
            start_s = self.clock.now()
            k = 0
            while st.result is None:
                if until is not None and until():
                    return
                if self.stop.requested:
                    self.interrupt()
                    break
                if not self.tick():
                    break
                k += 1
                if idle is not None:
                    idle(start_s + k * self.period_s)
                self.clock.sleep_until(start_s + k * self.period_s)  # start + k·period: no drift
        except KeyboardInterrupt:
            self.stop.request(2)
            self.interrupt()
        except Exception as exc:  # noqa: BLE001 - the fault boundary: any bug must brake the robot
            self.fault(*classify_fault(exc))

    def close(self) -> None:
        """Close the backend (idempotent); a run that never ended is recorded as faulted first."""
        if self._opened and self.state.result is None:
            self.fault(FaultKind.EXCEPTION, "run closed before it ended")
        if self._opened:
            self._opened = False
            self.backend.close()
