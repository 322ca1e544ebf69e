"""The runner: one tick = read frame → safety checks → active step update → send → record.

Triggers fire only when a state ends (a step's Status is not RUNNING), never
per tick. Faults are exceptions (sensor checks, backend errors, bugs): the
runner sends BRAKE in the same tick, calls ``safe_stop``, flushes telemetry
and writes the summary. A stop request (Ctrl-C / SIGTERM through
:mod:`airo_mission.engine.signals`) is handled the same way with the result
``interrupted``. The engine never reads ground truth; ``RunResult`` carries
``backend.ground_truth()`` for evaluation only.
"""

from __future__ import annotations

import math
import time
from typing import Any

from airo_mission.backends.base import BRAKE, Backend, Command, SensorFrame
from airo_mission.control.filters import RCFilter
from airo_mission.engine.abort_return import AbortReturn
from airo_mission.engine.checkpoint import capture, write_checkpoint
from airo_mission.engine.clock import Clock, SimClock, WallClock
from airo_mission.engine.compiler import BEGIN, MISSION_TIMEOUT, step_state
from airo_mission.engine.context import TickContext
from airo_mission.engine.frameless import frameless_tick
from airo_mission.engine.machine import build_machine
from airo_mission.engine.plan import Plan
from airo_mission.engine.result import EXIT_CODES, RunResult, StepRecord, runner_summary
from airo_mission.engine.resume import (
    FrameShift,
    ResumePoint,
)
from airo_mission.engine.safety import FaultKind, SafetyMonitor, SensorCheckFault
from airo_mission.engine.signals import StopRequest
from airo_mission.engine.status import Outcome, Status
from airo_mission.errors import BackendError, SensorFault, StaleSensorError
from airo_mission.telemetry.recorder import Recorder

__all__ = ["Runner", "RunResult", "execute", "EXIT_CODES", "backend_options", "RESUME"]

#: The trigger that takes a resumed run from ``idle`` to the checkpoint's step.
RESUME = "resume"


class Runner:
    """Drives one mission on one backend. ``tick()`` is one step; ``run()`` loops on the clock."""

    def __init__(
        self,
        plan: Plan,
        backend: Backend,
        *,
        clock: Clock | None = None,
        recorder: Recorder | None = None,
        seed: int | None = None,
        stop: StopRequest | None = None,
        resume: ResumePoint | None = None,
    ) -> None:
        self.plan = plan
        self.mission = plan.loaded.mission
        self.robot = plan.loaded.robot
        self.backend = backend
        self.period_s = float(getattr(backend, "period_s", 0.05))
        self.clock = clock or (SimClock() if backend.simulated_time else WallClock())
        self.recorder = recorder or Recorder(None)
        self.seed = seed
        self.stop = stop or StopRequest()
        self.steps = plan.steps
        self.records = [StepRecord() for _ in self.steps]
        self.ctx = TickContext(emit=self._emit)
        self.safety = SafetyMonitor(self.mission.safety, self.robot, noisy_sensors=backend.noisy_sensors)
        self.tau_filter = RCFilter(self.mission.control.torque_filter_cutoff_hz, self.period_s)
        self.abort_return = AbortReturn(self.mission.control.torque_nm, self.mission.control.speed_mps)
        self.machine, self.model = build_machine(plan.spec, self)
        self._active: Any = None
        self._active_index: int | None = None
        self._machine_error: BaseException | None = None
        self.result: str | None = None
        self.reason = ""
        self.exit_code: int | None = None
        self.ticks = 0
        self.t0_s: float | None = None
        self.last_command: Command | None = None
        self.last_row: tuple[Any, ...] | None = None
        #: consecutive ticks whose read() failed (see _frameless_tick)
        self.frameless_ticks = 0
        self._wall_start = 0.0
        self._opened = False
        # inverse gains of the sensing chain (eqs 1, 2, 4), hoisted out of the tick
        self._inv_r1 = 1.0 / self.robot.pot1_gear_ratio
        self._inv_r2 = 1.0 / self.robot.pot2_gear_ratio
        self._ke = self.robot.sea_stiffness_nm_per_deg
        # checkpoint and resume (engine/checkpoint.py, engine/resume.py)
        self.resume = resume
        self._checkpoint_seq = 0
        self.resume_records: list[dict[str, Any]] = []
        self._shift: FrameShift | None = None
        #: set by catch_up: stop as soon as the checkpoint (step, attempt) is reached
        self.target: tuple[int, int] | None = None
        self.reached = False
        #: the backend was re-driven to the checkpoint before this resumed run (engine/catch_up.py)
        self.caught_up = False
        if resume is not None:
            self._restore(resume)

    def _restore(self, point: ResumePoint) -> None:
        """Steps before the checkpoint's as recorded; the resume trigger into the checkpoint's step."""
        cp = point.checkpoint
        for i in range(cp.resume_step):
            doc, rec, step = cp.steps[i], self.records[i], self.steps[i]
            rec.result, rec.reason = str(doc["result"]), str(doc["reason"])
            rec.started_s, rec.ended_s = doc["started_s"], doc["ended_s"]
            step.restore(int(doc["attempts"]), list(doc["detections"]))
        self._checkpoint_seq = cp.seq
        self.resume_records = [*cp.resumes, point.record()]
        self.ticks = point.rows
        self._shift = FrameShift(point.last_t_s, self.period_s)
        self.machine.add_transition(RESUME, "idle", step_state(cp.resume_step))

    # ------------------------------------------------------------- machine hooks
    def enter_step(self, index: int, event: Any) -> None:
        step = self.steps[index]
        self._active, self._active_index = step, index
        rec = self.records[index]
        rec.started_s, rec.result = self.ctx.t_s, "running"
        step.enter(self.ctx)
        point = self.resume
        if point is not None and index == point.step and self.ticks == point.rows:
            cp = point.checkpoint
            step.restore(point.attempt, list(cp.steps[index]["detections"]))
            if cp.reason == "retry" and cp.steps[index]["started_s"] is not None:
                rec.started_s = cp.steps[index]["started_s"]

    def exit_step(self, index: int, event: Any) -> None:
        step = self.steps[index]
        outcome = step.outcome
        status = outcome.status if outcome is not None else Status.FAILURE
        self.records[index].ended_s = self.ctx.t_s
        step.exit(self.ctx, status)

    def enter_phase(self, index: int, phase: str, event: Any) -> None:
        self.steps[index].enter_phase(phase, self.ctx)

    def enter_special(self, name: str, event: Any) -> None:
        self._active, self._active_index = None, None
        if name == "aborting":
            self._active = self.abort_return
            self.abort_return.enter(self.ctx)

    def can_retry(self, event: Any) -> bool:
        return self._active is not None and bool(self._active.can_retry())

    def machine_exception(self, event: Any) -> None:
        err = getattr(event, "error", None)
        if err is not None and not isinstance(err, Exception):
            raise err  # KeyboardInterrupt / SystemExit are not faults to swallow
        self._machine_error = err

    # ------------------------------------------------------------- recording
    def emit(self, name: str, data: dict[str, Any]) -> None:
        """Record one event (``t_s`` and ``distance_m`` of the current tick added)."""
        self._emit(name, data)

    def _emit(self, name: str, data: dict[str, Any]) -> None:
        record = {"t_s": self.ctx.t_s, "distance_m": self.ctx.odometry_m, "event": name}
        record.update(data)
        self.recorder.event(record)

    def _checkpoint(self, reason: str, resume_step: int, attempt: int) -> None:
        """Write checkpoint.json (atomically) and a ``checkpoint`` event; only with a run directory."""
        if self.target == (resume_step, attempt):
            self.reached = True
        run_dir = self.recorder.run_dir
        if run_dir is None:
            return
        self._checkpoint_seq += 1
        cp = capture(self, self._checkpoint_seq, reason, resume_step, attempt)
        write_checkpoint(run_dir, cp)
        self._emit(
            "checkpoint", {"seq": cp.seq, "reason": reason, "resume_step": resume_step, "resume_attempt": attempt}
        )

    # ------------------------------------------------------------- lifecycle
    def start(self) -> None:
        """Open the backend and record the start (idempotent)."""
        if self._opened:
            return
        self._wall_start = time.perf_counter()
        if self.resume is None:
            self.recorder.write_mission(self.plan.loaded.text)
        self.backend.open()
        self._opened = True
        if self.resume is None:
            self._emit("run_started", {"mission": self.mission.name, "seed": self.seed, "state": self.model.state})

    @property
    def finished(self) -> bool:
        return self.result is not None

    def tick(self) -> bool:
        """One control period. Returns True while the mission is still running.

        Raises the fault exceptions (SensorCheckFault, BackendError, ...); ``run()``
        turns them into a braked, recorded fault.
        """
        if self.result is not None:
            return False  # already ended; never command a stopped robot again
        try:
            frame: SensorFrame = self.backend.read()
        except BackendError as exc:
            return frameless_tick(self, exc)  # no new frame this tick (engine/frameless.py)
        if self._shift is not None:
            frame = self._shift.apply(frame)
        ctx = self.ctx
        p1, p2, odo = frame.psi1_deg, frame.psi2_deg, frame.odometry_m
        theta3in = p1 * self._inv_r1  # eq. (1)
        theta3 = p2 * self._inv_r2  # eq. (2)
        tau3 = self._ke * (theta3in - theta3)  # eqs (3), (4)
        ctx.t_s, ctx.odometry_m = frame.t_s, odo
        ctx.theta3in_deg, ctx.theta3_deg, ctx.tau3_nm = theta3in, theta3, tau3
        self.safety.check(frame, self.clock.now(), tau3)
        if self.frameless_ticks:
            self._emit("frames_resumed", {"ticks_without_frame": self.frameless_ticks})
            self.frameless_ticks = 0
        tau3f = self.tau_filter.update(tau3) if math.isfinite(tau3) else tau3
        ctx.tau3_filtered_nm = tau3f
        if self.t0_s is None:
            self._begin(frame)
        active = self._active
        if active is None:  # a final state
            self._finish_from_state()
            return False
        status, command = active.update(frame, ctx)
        self.backend.send(command)
        self.last_command = command
        row = (
            frame.t_s,
            self.model.state,
            command.mode.name,
            p1,
            p2,
            theta3in,
            theta3,
            tau3,
            tau3f,
            ctx.delta_psi2_deg,
            command.torque_nm,
            command.angle_deg,
            odo,
            frame.wheel_speed_mps,
            ctx.detector_statistic,
        )
        self.recorder.row(row)
        self.last_row = row
        self.ticks += 1
        if status is not Status.RUNNING:
            self._fire(active.outcome)
        elif frame.t_s - (self.t0_s or 0.0) > self.mission.safety.mission_timeout_s:
            self._fire(
                Outcome(
                    MISSION_TIMEOUT,
                    f"mission_timeout_s {self.mission.safety.mission_timeout_s} s exceeded",
                    Status.FAILURE,
                )
            )
        if self._active is None:
            self._finish_from_state()
            return False
        return True

    def _begin(self, frame: SensorFrame) -> None:
        """The first tick: into step 0, or for a resumed run into the checkpoint's step."""
        point = self.resume
        if point is None:
            self.t0_s = frame.t_s
            self.ctx.notes["entry_odometry_m"] = frame.odometry_m
            self._fire(Outcome(BEGIN, "mission started"))
            self._checkpoint("started", 0, 1)
            return
        cp, shift = point.checkpoint, self._shift
        self.t0_s = cp.t0_s
        self.ctx.notes["entry_odometry_m"] = cp.entry_odometry_m
        self._emit(
            "resumed",
            {
                "mission": self.mission.name,
                "seed": self.seed,
                **point.record(),
                "time_offset_s": shift.time_offset_s if shift is not None else 0.0,
                "caught_up": self.caught_up,
                "set_aside": [list(p) for p in point.set_aside],
            },
        )
        self._fire(Outcome(RESUME, f"resumed from checkpoint {cp.seq} at step {point.step}, attempt {point.attempt}"))
        self._checkpoint("resumed", point.step, point.attempt)

    def _fire(self, outcome: Outcome | None) -> None:
        if outcome is None:
            raise RuntimeError(f"state {self.model.state} ended without an outcome")
        source = self.model.state
        index = self._active_index
        attempts_before = self.steps[index].attempts if index is not None else 0
        if outcome.status is Status.FAILURE:
            data: dict[str, Any] = {"state": source, "reason": outcome.reason}
            if index is not None:
                data.update(step=index, attempt=self.steps[index].attempts)
            self._emit(outcome.event, data)
        self.model.trigger(outcome.event)
        if self._machine_error is not None:
            err, self._machine_error = self._machine_error, None
            raise err
        dest = self.model.state
        self._emit("transition", {"trigger": outcome.event, "from": source, "to": dest, "reason": outcome.reason})
        if index is None:
            return
        if not dest.startswith(f"step{index}_") and dest != f"step{index}":
            self._close_step(index, outcome, dest)
            if self.records[index].result == "completed":
                self._checkpoint("step_completed", index + 1, 1)
        elif self.steps[index].attempts > attempts_before:
            self._checkpoint("retry", index, self.steps[index].attempts)

    def _close_step(self, index: int, outcome: Outcome, dest: str) -> None:
        rec = self.records[index]
        step = self.steps[index]
        if outcome.event == type(step).spec.success:
            rec.result, rec.reason = "completed", outcome.reason
            return
        rec.result = "aborted"
        retryable = {t for t, _ in type(step).spec.retryable}
        if outcome.event in retryable:
            rec.reason = (
                f"retries exhausted after {step.attempts} attempt(s); last: {outcome.event}: {outcome.reason}"
            )
            self._emit("retries_exhausted", {"step": index, "attempts": step.attempts, "reason": rec.reason})
        else:
            rec.reason = f"{outcome.event}: {outcome.reason}"
        if not self.reason:
            self.reason = f"step {index} ({self.plan.kinds[index]}): {rec.reason}"

    def _finish_from_state(self) -> None:
        state = self.model.state
        if state == "completed":
            self.result = "completed"
            self.reason = f"all {len(self.steps)} steps completed"
        elif state == "aborted":
            self.result = "aborted"
            self.reason = self.reason or "aborted"
        else:  # pragma: no cover - faulted/interrupted are set by their own paths
            self.result = state
        self.exit_code = EXIT_CODES.get(self.result, 1)
        try:
            self.backend.send(BRAKE)  # rest safely with the joint held and wheels braked
            self.last_command = BRAKE
        except BackendError:
            pass

    # ------------------------------------------------------------- faults and stops
    def _safe_stop(self) -> None:
        """BRAKE now, then the backend's own safe stop; best effort, never raises."""
        try:
            self.backend.send(BRAKE)
            self.last_command = BRAKE
        except Exception as exc:  # noqa: BLE001 - already stopping; record and go on
            self._emit("brake_send_failed", {"error": f"{type(exc).__name__}: {exc}"})
        try:
            self.backend.safe_stop()
        except Exception as exc:  # noqa: BLE001
            self._emit("safe_stop_failed", {"error": f"{type(exc).__name__}: {exc}"})

    def _end_abnormally(self, result: str, state: str, kind: str, reason: str, exit_code: int) -> None:
        source = self.model.state
        self._safe_stop()
        index = self._active_index
        self._emit("fault" if result == "faulted" else "interrupted", {"kind": kind, "state": source, "reason": reason})
        if index is not None:
            rec = self.records[index]
            rec.result, rec.reason, rec.ended_s = result, f"{kind}: {reason}", self.ctx.t_s
        self.machine.set_state(state, model=self.model)
        self._emit("transition", {"trigger": kind, "from": source, "to": state, "reason": reason})
        self._active, self._active_index = None, None
        self.result, self.reason, self.exit_code = result, f"{kind}: {reason}", exit_code
        self.recorder.flush()

    def fault(self, kind: str, reason: str) -> None:
        self._end_abnormally("faulted", "faulted", kind, reason, EXIT_CODES["faulted"])

    def interrupt(self) -> None:
        name = "SIGTERM" if self.stop.exit_code == 143 else "SIGINT"
        self._end_abnormally("interrupted", "interrupted", name.lower(), f"stopped by {name}", self.stop.exit_code)

    # ------------------------------------------------------------- the loop
    def run(self) -> RunResult:
        """Loop ``tick()`` on the clock's drift-free schedule until a final state, then report."""
        try:
            try:
                self.start()
                start_s = self.clock.now()
                k = 0
                while True:
                    if self.stop.requested:
                        self.interrupt()
                        break
                    if not self.tick():
                        break
                    k += 1
                    self.clock.sleep_until(start_s + k * self.period_s)  # start + k·period: no drift
            except SensorCheckFault as exc:
                self.fault(exc.kind, str(exc))
            except BackendError as exc:
                self.fault(FaultKind.BACKEND, str(exc))
            except StaleSensorError as exc:  # a backend's own timeout (CAN)
                self.fault(FaultKind.STALE, str(exc))
            except SensorFault as exc:  # raised by a backend itself
                self.fault(FaultKind.SENSOR, str(exc))
            except KeyboardInterrupt:
                self.stop.request(2)
                self.interrupt()
            except Exception as exc:  # noqa: BLE001 - the fault boundary: any bug must brake the robot
                self.fault(FaultKind.EXCEPTION, f"{type(exc).__name__}: {exc}")
            ground_truth = self.backend.ground_truth() if self._opened else None
        finally:
            try:
                if self._opened:
                    self.backend.close()
            finally:
                summary = self.summary()
                self.recorder.write_summary(summary)
                self.recorder.close()
        return RunResult(
            summary=summary,
            exit_code=int(summary["exit_code"]),
            run_dir=self.recorder.run_dir,
            ground_truth=ground_truth,
            events=list(self.recorder.events),
            telemetry_lines=self.recorder.lines,
        )

    def summary(self) -> dict[str, Any]:
        """The summary.json document of the run so far (also after a fault)."""
        return runner_summary(self)


# execute() and backend_options() live in engine/execute.py; importable from here as before.
from airo_mission.engine.execute import backend_options, execute  # noqa: E402
