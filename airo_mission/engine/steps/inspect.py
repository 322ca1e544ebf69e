"""``inspect``: stop the wheels, hold the joint torque, dwell ``dwell_s``, and record the stop (captures).

The stop's ``code`` and ``note`` (observation code and free text) go into
its ``inspection_started`` event. A ``capture`` plugin
(:mod:`airo_mission.captures`) is called once at the stop: in simulated time
before the dwell starts (simulated time stands still, so a dry-run stays
deterministic), on the wall clock in a thread beside the control loop (the
wheels stay stopped and commands keep going out); the stop then lasts until
the dwell has passed and the capture has ended or overrun its timeout. Its
outcome is a ``capture`` event (files stored, or why it failed); a failed
capture never fails the mission.
"""

from __future__ import annotations

import threading
from typing import ClassVar

from pydantic import ValidationError

from airo_mission.backends.base import Command, Mode, SensorFrame
from airo_mission.captures import Capture, CaptureRequest, CaptureResult
from airo_mission.engine.context import MissionContext, TickContext
from airo_mission.engine.status import RUNNING, Status
from airo_mission.engine.steps.base import StepBehaviour, StepSpec
from airo_mission.errors import AiroMissionError, ConfigError
from airo_mission.mission.model import InspectParams
from airo_mission.registry import CAPTURES, Registry

__all__ = ["InspectBehaviour"]


class InspectBehaviour(StepBehaviour):
    """Holds τ3d (wheels stay pressed on the wall) with the wheels stopped; records the stop."""

    Params: ClassVar[type[InspectParams]] = InspectParams
    kind: ClassVar[str] = "inspect"
    spec: ClassVar[StepSpec] = StepSpec(success="done", failures=())

    def __init__(self, params: InspectParams, step_index: int, mission_ctx: MissionContext) -> None:
        super().__init__(params, step_index, mission_ctx)
        self.command = Command(Mode.TORQUE, torque_nm=self.torque_nm(), wheel_speed_mps=0.0)
        self.start_s = 0.0
        self.capturer = self._capturer(params)
        self._thread: threading.Thread | None = None
        self._result: CaptureResult | None = None
        self._capture_since_s = 0.0

    def _capturer(self, params: InspectParams) -> tuple[str, Capture] | None:
        """The configured capture plugin, built now (a bad name or parameter is a ConfigError, exit 2)."""
        if params.capture is None:
            return None
        ((name, raw),) = params.capture.items()
        cls = Registry(CAPTURES, "capture").get(name)
        try:
            return name, cls(cls.Params.model_validate(raw or {}))
        except ValidationError as exc:
            msgs = "; ".join(f"{'.'.join(str(p) for p in e['loc']) or name}: {e['msg']}" for e in exc.errors())
            raise ConfigError(f"step {self.index} (inspect): capture '{name}': {msgs}") from None

    def enter(self, ctx: TickContext) -> None:
        super().enter(ctx)
        p = self.params
        # a resumed stop dwells what remains; what the record holds of it already is not done again
        resumed = self.take_progress()
        done = resumed.recorded if resumed is not None else frozenset()
        if "inspection_started" not in done:
            ctx.event("inspection_started", label=p.label, dwell_s=p.dwell_s,
                      **{k: v for k, v in (("code", p.code), ("note", p.note)) if v is not None})
        self._result, self._thread = None, None
        if self.capturer is not None and "capture" not in done:
            self._start_capture(ctx)
        self.start_s = ctx.t_s - (resumed.done_s if resumed is not None else 0.0)

    def _start_capture(self, ctx: TickContext) -> None:
        assert self.capturer is not None
        _, capture = self.capturer
        m = self.mission_ctx
        request = CaptureRequest(self.params.label, self.index, ctx.t_s, ctx.odometry_m, m.run_dir,
                                 self.params.code, self.params.note, m.recent_rows)
        self._capture_since_s = ctx.t_s
        if not m.realtime:
            self._result = _safely(capture, request)
            self._report(ctx)
            return

        def work() -> None:
            self._result = _safely(capture, request)

        self._thread = threading.Thread(target=work, name=f"capture-step{self.index}", daemon=True)
        self._thread.start()

    def _report(self, ctx: TickContext) -> None:
        assert self.capturer is not None and self._result is not None
        r = self._result
        ctx.event("capture", step=self.index, label=self.params.label, capture=self.capturer[0], ok=r.ok,
                  files=list(r.files), message=r.message)

    def shift_time(self, dt_s: float) -> None:
        self.start_s += dt_s  # a hold does not count as dwell time

    def update(self, frame: SensorFrame, ctx: TickContext) -> tuple[Status, Command]:
        if self._thread is not None:  # the wall clock: a capture beside the loop
            if self._thread.is_alive():
                assert self.capturer is not None
                limit = self.capturer[1].timeout_s
                if ctx.t_s - self._capture_since_s <= limit:
                    return RUNNING, self.command
                self._result = CaptureResult(False, (), f"capture overran its {limit:g} s; the stop goes on")
            self._thread = None
            self._report(ctx)
        if ctx.t_s - self.start_s >= self.params.dwell_s - 1e-9:
            return self.succeed("done", f"inspected '{self.params.label}'"), self.command
        return RUNNING, self.command


def _safely(capture: Capture, request: CaptureRequest) -> CaptureResult:
    """A capture's result, or a failed one for any error it raises (a capture never stops the mission)."""
    try:
        result = capture.capture(request)
    except (AiroMissionError, OSError, ValueError, RuntimeError) as exc:
        return CaptureResult(False, (), f"{type(exc).__name__}: {exc}")
    return result if isinstance(result, CaptureResult) else CaptureResult(False, (), f"returned {result!r}")
