"""The runner: one tick = read frame → safety checks → operator commands → executor.update() → send → row.

The runner only ticks. It owns one :class:`~airo_mission.engine.state.RunState`
and tells its observers (recorder, summary reducer, checkpointer, live views:
the session registers them) every telemetry row and every event; nobody else
touches its internals. Every change of the run — a step's outcome, an
operator's command, a fault, a signal — is decided by the
:class:`~airo_mission.engine.executor.Executor` (one transition table, one
``transition()``); the operator's commands by the
:class:`~airo_mission.engine.operating.OperatorDesk`. Faults are exceptions
(sensor checks, backend errors, bugs, a recorder that cannot write): the
executor's fault edge brakes first, then records; a stop request (Ctrl-C /
SIGTERM) takes its interrupt edge. How the run begins is an :class:`Entry`
the session hands in.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterable
from typing import Any

from airo_mission.backends.base import Backend, Command, Mode, SensorFrame
from airo_mission.control.filters import RCFilter
from airo_mission.engine.abort_return import AbortReturn
from airo_mission.engine.clock import Clock, SimClock, WallClock
from airo_mission.engine.compiler import FAULT, INTERRUPT
from airo_mission.engine.context import TickContext
from airo_mission.engine.entry import Entry
from airo_mission.engine.executor import Executor
from airo_mission.engine.operating import OperatorDesk
from airo_mission.engine.operator import CommandQueue, OperatorView
from airo_mission.engine.operator_script import OperatorScript
from airo_mission.engine.plan import Plan
from airo_mission.engine.safety import FaultKind, SafetyMonitor, classify_fault
from airo_mission.engine.signals import StopRequest
from airo_mission.engine.state import RunState
from airo_mission.engine.status import RUNNING, Status
from airo_mission.errors import BackendError
from airo_mission.exit_codes import ExitCode
from airo_mission.robot.sensing import SensingChain
from airo_mission.telemetry.recorder import json_safe
from airo_mission.telemetry.rows import TelemetryRow

__all__ = ["Runner"]

#: ``Mode`` → its name for the row's ``mode`` column
_MODE_NAMES: dict[Mode, str] = {m: m.name for m in Mode}


class Runner:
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
        abort_return = AbortReturn(mission.control.torque_nm, mission.control.speed_mps)
        self.executor = Executor(plan.spec, plan.steps, plan.kinds, abort_return, backend, self.state, self.ctx,
                                 self._emit, send=self._send, started_s=self.entry.started_s)
        self.desk = OperatorDesk(mission, self.state, self.ctx, self.executor, commands, script,
                                 lambda: self.last_command)
        self.commands = self.desk.commands
        self._opened = False
        self.wall_start_s = 0.0
        self.last_command: Command | None = None
        self.last_row: TelemetryRow | None = None
        #: ``time.perf_counter()`` when the running tick began (None between ticks; the watchdog reads it)
        self.busy_since: float | None = None
        #: the thread that took the run over from a tick that did not return (engine/watchdog.py)
        self._abandoned_by: int | None = None
        #: one stop at a time: the loop's own, or the watchdog's
        self._end_lock = threading.RLock()

    def _send(self, command: Command) -> None:
        if self._abandoned_by is not None and threading.get_ident() != self._abandoned_by:
            return  # an abandoned tick came back: the run is over, it commands nothing
        self.backend.send(command)
        self.last_command = command

    def take_over(self, why: str) -> bool:
        """End the run from the watchdog's thread (``why``: ``stop`` or ``overrun``); False if already ended."""
        got = self._end_lock.acquire(timeout=0.2)  # the loop may be ending it right now; never wait on it long
        try:
            if self.state.result is not None:
                return False
            self._abandoned_by = threading.get_ident()
            if why == "stop":
                self.interrupt()
            else:
                busy = time.perf_counter() - (self.busy_since or time.perf_counter())
                active = self.executor.active
                self.fault(FaultKind.OVERRUN, f"a tick of {self.executor.state} ({type(active).__name__}) has not "
                           f"returned for {busy:.2f} s: the call is abandoned")
            return True
        finally:
            if got:
                self._end_lock.release()

    @property
    def model(self) -> Executor:
        """The executor: ``runner.model.state`` is the current state's name (``step1_approach``)."""
        return self.executor

    def view(self) -> OperatorView:
        """The run as the operator's decisions see it."""
        return self.desk.view()

    def availability(self) -> dict[str, str | None]:
        """Every command's refusal reason now (None: allowed) — what a live view or a console shows."""
        return self.desk.availability()

    def subscribe(self, observer: Any) -> None:
        """Send ``observer`` this run's events (``event(record)``) and rows (``row(row)``) from now on."""
        if hasattr(observer, "event"):
            self._event_sinks.append(observer.event)
        if hasattr(observer, "row"):
            self._row_sinks.append(observer.row)

    # ------------------------------------------------------------- events
    def _emit(self, name: str, data: dict[str, Any]) -> None:
        """One event at this tick's time and place, JSON-safe, to every observer."""
        if self._abandoned_by is not None and threading.get_ident() != self._abandoned_by:
            return  # an abandoned tick came back: its events are not the run's any more
        record = json_safe({"t_s": self.ctx.t_s, "distance_m": self.ctx.odometry_m, "event": name, **data,
                            **self._stamp})
        for sink in self._event_sinks:
            try:
                sink(record)
            except Exception:  # noqa: BLE001 - ending after a fault, a broken observer must not stop the rest
                if not self.executor.ending:
                    raise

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
        desk, ex = self.desk, self.executor
        if not desk.begun:
            self._begin(frame)
        if self.commands.pending or desk.script is not None:
            desk.take(frame)  # a brake ends the run here
            if st.result is not None:
                return False
        if ex.active is None:  # a final state
            return False
        if st.held:
            status, command = RUNNING, desk.held_command(frame)
            if st.result is not None:
                return False
        else:
            status, command = ex.update(frame)
        if self._abandoned_by is not None:
            return False  # the watchdog ended the run while this tick was away
        self.backend.send(command)
        self.last_command = command
        # in TelemetryRow's field order, which the golden run (tests/test_telemetry_golden.py) checks column by column
        row = TelemetryRow(
            frame.t_s,  # t_s
            ex.state,  # state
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
        )
        for sink in self._row_sinks:
            sink(row)
        self.last_row = row
        st.tick += 1
        ex.settle(status, frame.t_s - (st.t0_s or 0.0) - st.held_s, self._timeout_s)
        return st.result is None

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
        self.desk.begun = True
        e, st = self.entry, self.state
        st.t0_s = e.t0_s if e.t0_s is not None else frame.t_s
        st.entry_odometry_m = e.entry_odometry_m if e.entry_odometry_m is not None else frame.odometry_m
        self.ctx.entry_odometry_m = st.entry_odometry_m
        if e.event is not None:
            self._emit(e.event, e.event_data() if e.event_data is not None else {})
        else:
            self._emit("mission_started", {"entry_odometry_m": st.entry_odometry_m})
        self.executor.transition(e.trigger, e.reason, status=Status.SUCCESS)
        self.executor.checkpoint(*e.checkpoint)

    # ------------------------------------------------------------- stops
    def fault(self, kind: str, reason: str) -> None:
        """End the run ``faulted`` (the executor's fault edge: BRAKE first, then the record)."""
        with self._end_lock:
            self.executor.stop(FAULT, kind, reason, int(ExitCode.FAULT))

    def interrupt(self) -> None:
        """End the run ``interrupted`` on a stop request (Ctrl-C: exit 130, SIGTERM: 143)."""
        name = "SIGTERM" if self.stop.exit_code == ExitCode.SIGTERM else "SIGINT"
        with self._end_lock:
            self.executor.stop(INTERRUPT, name.lower(), f"stopped by {name}", self.stop.exit_code)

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
                self.busy_since = time.perf_counter()
                going = self.tick()
                self.busy_since = None
                if not going:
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
