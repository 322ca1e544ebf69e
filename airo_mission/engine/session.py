"""A run session: builds backend, observers and runner for a loaded mission; resume and catch-up.

:func:`execute` is the one-call entry point the command line, campaigns and
tests use; :class:`Session` is the object behind it for callers that want to
watch (``subscribe``) or steer a run. A session

- resolves the backend by name through a registry (built-ins and plugins
  alike) and checks the run can start before anything is written;
- registers its observers on the runner, in this order: the summary reducer
  (the summary and checkpoints are folds over the events), the checkpointer
  (``checkpoint.json`` is written before its event line), the recorder (run
  directory), then every subscriber;
- for a resume (``resume=RUN_DIR``): checks the checkpoint against the mission
  file and backend, feeds the run's earlier events to the reducer (so the
  live summary is the one ``summarize`` rebuilds), sets the backend's old
  files aside, re-drives a simulated backend silently to the checkpoint
  (``Runner.run(until=...)``), wraps the backend to shift frame times, and
  hands the runner an :class:`~airo_mission.engine.runner.Entry` into the
  checkpoint's step — all before the first tick.
"""

from __future__ import annotations

import hashlib
import os
import sys
import threading
import time
import uuid
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import replace
from pathlib import Path
from typing import Any

from airo_mission import __version__
from airo_mission.backends.base import Backend, BackendContext
from airo_mission.engine.catch_up import catch_up
from airo_mission.engine.checkpoint import Checkpointer, ResumeError, command_record
from airo_mission.engine.clock import Clock, WallClock, utc_now
from airo_mission.engine.entry import Entry, resumed_entry
from airo_mission.engine.identity import differences, run_inputs
from airo_mission.engine.observers import RECENT_ROWS, EventsOnly, RowsInto
from airo_mission.engine.operator import CommandQueue, CommandResult, parse_command
from airo_mission.engine.operator_script import OperatorScript
from airo_mission.engine.plan import Plan, make_plan
from airo_mission.engine.reducer import SummaryReducer
from airo_mission.engine.result import RunResult
from airo_mission.engine.resume import (
    RESUME,
    ResumePoint,
    check_steps_before,
    prepare_resume,
    set_aside_backend_files,
)
from airo_mission.engine.runner import Runner
from airo_mission.engine.signals import StopRequest
from airo_mission.engine.watchdog import STOP_BOUND_S, StopWatchdog, tick_deadline_s
from airo_mission.errors import AiroMissionError
from airo_mission.mission.backend_options import options_for
from airo_mission.mission.loader import LoadedMission
from airo_mission.registry import BACKENDS, Registry
from airo_mission.telemetry.mcap_log import DRY_RUN_FLUSH_EVERY_ROWS, FLUSH_EVERY_ROWS, McapLog
from airo_mission.telemetry.observations import observation_rows, save_observations
from airo_mission.telemetry.recorder import Recorder
from airo_mission.telemetry.run_lock import RunDirClaim, claim_existing, claim_run_dir

__all__ = ["execute", "backend_options", "Session", "RunResult", "RESUME"]


def backend_options(loaded: LoadedMission, name: str, registry: Registry | None = None) -> Any:
    """This backend's validated options for the mission (mission/backend_options.py, ``options_for``)."""
    return options_for(loaded.mission.backend, name, registry or Registry(BACKENDS, "backend"))


class Session:
    """One run of one mission: backend, observers and runner, built and checked before the first tick."""

    def __init__(
        self,
        loaded: LoadedMission,
        *,
        backend_name: str | None = None,
        backend: Backend | None = None,
        out_dir: Path | None = None,
        seed: int | None = None,
        detector_override: dict[str, dict[str, Any]] | None = None,
        record: bool = True,
        clock: Clock | None = None,
        stop: StopRequest | None = None,
        runs_root: Path = Path("runs"),
        resume: Path | None = None,
        backends: Registry | None = None,
        steps: Registry | None = None,
        detectors: Registry | None = None,
        observers: list[Any] | None = None,
        operator_script: OperatorScript | None = None,
        run_dir_claim: RunDirClaim | None = None,
        operator: str | None = None,
        backend_label: str | None = None,
        overrides: dict[str, Any] | None = None,
    ) -> None:
        self.loaded = loaded
        self.detector_override = detector_override
        #: the run's resolved inputs (engine/identity.py): recorded, and a resume must match them
        self.inputs = run_inputs(loaded, detector_override=detector_override, overrides=overrides)
        self.backends = backends or Registry(BACKENDS, "backend")
        self.plan = make_plan(
            loaded, detector_override=detector_override, steps_registry=steps, detectors_registry=detectors
        )
        # the run directory is claimed and locked for the run (telemetry/run_lock.py); a caller that
        # claimed it already (its backend writes there) passes the claim and releases it itself
        if backend is None and resume is None:  # a backend that cannot work: an error before any run directory
            name = backend_name or loaded.mission.backend.name
            self.backends.get(name).check_options(backend_options(loaded, name, self.backends))
        self._own_claim = run_dir_claim is None
        self.claim = run_dir_claim
        if self.claim is None and resume is not None:
            self.claim = claim_existing(Path(resume))
        elif self.claim is None and record:
            self.claim = claim_run_dir(out_dir, loaded.mission.name, runs_root)
        try:
            self._setup(loaded, backend_name, backend, seed, resume, backend_label)
        except BaseException:
            self.release()
            raise
        self.clock = clock
        self.stop = stop
        self.reducer = SummaryReducer()
        self.subscribers: list[Any] = list(observers or [])
        self.recorder: Recorder | None = None
        self.mcap_log: McapLog | None = None
        self.runner: Runner | None = None
        self.commands = CommandQueue()
        self.operator_script = operator_script
        self.operator = operator
        #: a resumed run's events before this segment (the observations cover the whole run)
        self.earlier_events: list[dict[str, Any]] = []
        #: the run's records are closed once, by the loop's thread or by the watchdog's
        self._close_lock = threading.Lock()
        self._result: RunResult | None = None

    def release(self) -> None:
        """Let go of the run directory (idempotent; only a claim the session made itself)."""
        if self.claim is not None and self._own_claim:
            self.claim.release()

    def _setup(
        self, loaded: LoadedMission, backend_name: str | None, backend: Backend | None, seed: int | None,
        resume: Path | None,
        backend_label: str | None,
    ) -> None:
        """Resume point, backend name and seed, run directory, backend: checked before anything is written."""
        self.point: ResumePoint | None = None
        #: the run's id (a resumed run keeps its first segment's) and this segment's number
        self.run_id, self.segment = uuid.uuid4().hex, 0
        if resume is not None:
            seed = self._resume_point(loaded, seed)
        self.backend_name = backend_name or loaded.mission.backend.name
        #: what the run record calls the backend (its registry name, or e.g. ``can-emulated``)
        self.backend_label = backend_label or self.backend_name
        self.seed = seed
        if backend is None:
            cls = self.backends.get(self.backend_name)
            options = backend_options(loaded, self.backend_name, self.backends)
            if self.seed is None:
                self.seed = getattr(options, "seed", None)
        if self.point is not None:
            self._check_backend(loaded, self.point)
        self.run_dir: Path | None = self.claim.path if self.claim is not None else None
        if backend is None and resume is not None:
            cls.check_options(options)  # after the resume's own checks, whose messages say more
        if backend is None:
            backend = cls.from_context(
                BackendContext(loaded.mission, loaded.pipe, loaded.robot, options, run_dir=self.run_dir, seed=seed)
            )
        self.backend = backend

    def _resume_point(self, loaded: LoadedMission, seed: int | None) -> int | None:
        """The checkpoint to resume from, checked against this run's inputs; the seed (the run's own by default)."""
        assert self.claim is not None
        point = self.point = prepare_resume(self.claim.path, loaded)
        self.run_id = point.checkpoint.run_id or self.run_id
        self.segment = len(point.checkpoint.resumes) + 1
        changed = differences(point.checkpoint.inputs, self.inputs)
        if changed:
            raise ResumeError(
                f"--resume {point.run_dir}: not the inputs the run was made with: {'; '.join(changed)}; "
                "resume with the same files and no other overrides (the run's own are used again)"
            )
        return point.checkpoint.seed if seed is None else seed

    def _check_backend(self, loaded: LoadedMission, point: ResumePoint) -> None:
        """A run resumes on the backend it was made with (the command that does is in the message)."""
        made = point.checkpoint.backend
        if made == self.backend_label:
            return
        flags = "--backend can --emulate" if made == "can-emulated" else f"--backend {made}"
        raise ResumeError(
            f"--resume {point.run_dir}: the run was made with the {made} backend, not "
            f"{self.backend_label}; resume it with: airo-mission run {loaded.path} --resume {point.run_dir} {flags}"
        )

    def subscribe(self, observer: Any) -> None:
        """Add an observer (``event(record)`` and/or ``row(row)``) before the run starts."""
        if self.runner is not None:
            self.runner.subscribe(observer)
        else:
            self.subscribers.append(observer)

    def command(self, name: str, args: dict[str, Any] | None = None, source: str = "api") -> Future[CommandResult]:
        """Queue an operator command (thread-safe); the runner decides it at its next tick.

        The future resolves to accepted or refused-with-reason; a malformed
        command is a ConfigError here, before it is queued.
        """
        return self.commands.put(parse_command(name, args, source))

    # ------------------------------------------------------------- building
    def _run_started(self) -> dict[str, Any]:
        mission = self.loaded.mission
        return {
            "mission": mission.name,
            "seed": self.seed,
            "state": "idle",
            "backend": self.backend_label,
            "mission_sha256": self.loaded.sha256,
            "inputs": self.inputs,
            "steps": list(self.plan.kinds),
            "started_utc": utc_now(),
            "software_version": __version__,
            "job": {**(mission.job.model_dump() if mission.job is not None else {}),
                    **({"operator": self.operator} if self.operator else {})},
            "robot": {"profile": mission.robot, **self.backend.identity()},
        }

    def _entry(self) -> tuple[Entry, Plan]:
        point = self.point
        if point is None:
            return Entry(run_started=self._run_started(), run_id=self.run_id, segment=self.segment), self.plan
        entry, plan, self.backend = resumed_entry(point, self.plan, self.backend, mission=self.loaded.mission.name,
                                                  seed=self.seed, run_id=self.run_id, segment=self.segment)
        return entry, plan

    def build(self) -> Runner:
        """The runner, with every observer registered (a resume is prepared and caught up here)."""
        point = self.point
        if point is not None:
            self.earlier_events = point.events
            for record in self.earlier_events:
                self.reducer.event(record)
            check_steps_before(self.reducer, point)
            set_aside_backend_files(point)  # before the backend opens and writes its own files
            tau3f = catch_up(self.loaded, self.backend, point, detector_override=self.detector_override)
        entry, plan = self._entry()
        if point is not None:
            entry.tau3_filtered_nm = tau3f
        # the reducer folds the events; the rows it needs (the newest one) are taken at summary time
        observers: list[Any] = [EventsOnly(self.reducer)]
        realtime = isinstance(self.clock, WallClock) if self.clock is not None else not self.backend.simulated_time
        if self.run_dir is not None:
            observers.append(
                Checkpointer(
                    self.run_dir,
                    self.reducer,
                    durable=realtime,  # a simulated run's checkpoints: atomic by rename, no fsync (issue 25)
                    mission=self.loaded.mission.name,
                    mission_sha256=self.loaded.sha256,
                    backend=self.backend_label,
                    seed=self.seed,
                    run_id=self.run_id,
                    segment=self.segment,
                    inputs=self.inputs,
                    commands=[command_record(e) for e in self.earlier_events if e.get("event") == "operator_command"],
                )
            )
        self.recorder = Recorder(self.run_dir, append=point is not None, durable=realtime, run_id=self.run_id,
                                 segment=self.segment)
        if point is None:
            self._write_mission_copy()
        observers.append(self.recorder)
        if self.run_dir is not None:  # run.mcap beside the CSV, in crash-safe chunks (telemetry/mcap_log.py)
            # real time: a deadline to protect, so a writer thread and a chunk a second; a dry-run: blocks
            self.mcap_log = McapLog(self.run_dir, threaded=realtime,
                                    flush_every=FLUSH_EVERY_ROWS if realtime else DRY_RUN_FLUSH_EVERY_ROWS,
                                    mission=self.loaded.mission.name, run_id=self.run_id, segment=self.segment)
            observers.append(self.mcap_log)
        ctx = self.plan.mission_ctx
        ctx.run_dir = self.run_dir
        if any(getattr(getattr(s, "params", None), "capture", None) for s in self.plan.steps):
            recent: deque[Any] = deque(maxlen=RECENT_ROWS)  # for captures that show the last seconds
            observers.append(RowsInto(recent))
            ctx.recent_rows = lambda: tuple(recent)
        observers.extend(self.subscribers)
        self.runner = Runner(plan, self.backend, clock=self.clock, observers=observers, stop=self.stop, entry=entry,
                             commands=self.commands, script=self.operator_script)
        ctx.realtime = isinstance(self.runner.clock, WallClock)
        return self.runner

    @property
    def durable(self) -> bool:
        """The run's files are fsynced (a real-time run); a simulated run's are atomic by rename alone."""
        return self.recorder.durable if self.recorder is not None else True

    def _write_mission_copy(self) -> None:
        """``mission.yaml``: the file's own bytes (a BOM or CRLF kept, so its hash is the recorded one)."""
        assert self.recorder is not None
        raw: bytes | None = None
        try:
            raw = Path(self.loaded.path).read_bytes()
        except OSError:
            raw = None
        if self.run_dir is None or raw is None or hashlib.sha256(raw).hexdigest() != self.loaded.sha256:
            self.recorder.write_mission(self.loaded.text)  # a mission given as text, or a file changed since
            return
        self.recorder.write_mission(raw)

    # ------------------------------------------------------------- running
    def summary(self) -> dict[str, Any]:
        """The summary.json document of the run so far (live-only fields included)."""
        runner = self.runner
        extra: dict[str, Any] = {}
        ticks = None
        if runner is not None:
            if runner.last_row is not None:
                self.reducer.newest_row(runner.last_row)
            wall = time.perf_counter() - runner.wall_start_s if runner.wall_start_s else 0.0
            extra = {"wall_time_s": wall, "overruns": runner.clock.overruns}
            ticks = runner.state.tick
        return self.reducer.summary(extra=extra, ticks=ticks)

    def _write_observations(self) -> str | None:
        """``observations.csv``/``.json`` of the run from its events (None, or one line why not)."""
        if self.run_dir is None or self.recorder is None:
            return None
        try:
            rows = observation_rows(self.loaded, [*self.earlier_events, *self.recorder.events])
            save_observations(self.run_dir, self.loaded.mission.name, rows, durable=self.recorder.durable)
        except (AiroMissionError, OSError) as exc:
            return f"observations not written: {exc}"
        return None

    def run(self, idle: Callable[[float], None] | None = None) -> RunResult:
        """Run to the end (faults included) and write the summary; the backend is closed after.

        ``idle(next_tick_s)`` runs between ticks (a live view, status lines).
        A watchdog beside the loop (engine/watchdog.py) ends the run itself
        when the loop does not answer a stop within 0.5 s, or (real time) a
        tick overruns its deadline.
        """
        runner = self.runner or self.build()
        realtime = isinstance(runner.clock, WallClock)
        watchdog = StopWatchdog(runner, on_takeover=self._taken_over,
                                tick_deadline_s=tick_deadline_s(runner.period_s) if realtime else None)
        ground_truth = None
        watchdog.start()
        try:
            runner.run(idle=idle)
            ground_truth = self.backend.ground_truth() if runner.state.result is not None else None
        finally:
            watchdog.close()
            result = self._close(runner)
            if watchdog.took_over is not None:
                runner.close()  # the abandoned tick has come back: now the backend can be closed
        return replace(result, ground_truth=ground_truth) if watchdog.took_over is None else result

    def _taken_over(self) -> None:
        """The watchdog ended the run (the loop is stuck): records closed; a command-line process exits."""
        assert self.runner is not None
        result = self._close(self.runner, close_backend=False)
        if self.runner.stop.owns_process:
            sys.stderr.write(f"airo-mission: the run did not answer within {STOP_BOUND_S} s: braked, summary "
                             f"written; exiting {result.exit_code}\n")
            sys.stderr.flush()
            os._exit(result.exit_code)

    def _close(self, runner: Runner, *, close_backend: bool = True) -> RunResult:
        """Close the backend, write the summary and observations, close the recorders (once)."""
        with self._close_lock:
            if self._result is None:
                self._result = self._write_records(runner, close_backend)
            return self._result

    def _write_records(self, runner: Runner, close_backend: bool) -> RunResult:
        try:
            if close_backend:
                runner.close()
        finally:
            summary = self.summary()
            problem = self._write_observations()  # the report's table; never fails the run
            if problem is not None:
                summary["observations_error"] = problem
            assert self.recorder is not None
            error = self._closing_error(summary)
        exit_code = int(summary["exit_code"]) if error is None else 3
        return RunResult(
            summary=summary,
            exit_code=exit_code,
            run_dir=self.run_dir,
            ground_truth=None,
            events=list(self.recorder.events),
            telemetry_lines=self.recorder.lines,
            recording_error=error,
        )

    def _closing_error(self, summary: dict[str, Any]) -> str | None:
        """Write the summary, close run.mcap and the recorder, release the directory: the first error, if any."""
        assert self.recorder is not None
        error = None
        try:
            self.recorder.write_summary(summary)
        except OSError as exc:
            error = f"cannot write {exc.filename or self.run_dir}: {exc.strerror or exc}"
        try:
            if self.mcap_log is not None:  # its thread writes what is queued (run_ended closed it already)
                self.mcap_log.close()
        except OSError as exc:
            error = error or f"cannot write {exc.filename or self.run_dir}: {exc.strerror or exc}"
        try:
            self.recorder.close()
        except OSError as exc:
            error = error or f"cannot write {exc.filename or self.run_dir}: {exc.strerror or exc}"
        finally:
            self.release()
        return error


def execute(loaded: LoadedMission, **kwargs: Any) -> RunResult:
    """Run a loaded mission to the end and return its result (see :class:`Session` for the options).

    ``backend`` passes a ready instance (replay, CAN tests); otherwise the
    backend named ``backend_name`` (default: the mission's) is built through
    the registry. ``record=False`` keeps everything in memory. ``resume``
    names a run directory to continue from its checkpoint (``out_dir`` is
    then not used; the seed defaults to the checkpoint's); a ResumeError
    (exit 2) when it cannot be resumed with this mission file and backend.
    """
    return Session(loaded, **kwargs).run()
