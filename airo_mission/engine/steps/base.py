"""The step lifecycle (after py_trees' behaviours) and what the compiler needs to know.

``__init__(params, step_index, mission_ctx)`` is configuration only, with no
robot around. ``enter(ctx)`` runs each time the step's state is entered;
``enter_phase(phase, ctx)`` each time one of its sub-states is entered (the
state machine calls both). ``update(frame, ctx)`` is called once per tick,
never blocks, and returns ``(Status, Command)``: RUNNING keeps the state,
SUCCESS/FAILURE end it and :attr:`StepBehaviour.outcome` names the trigger and reason.
``exit(ctx, status)`` runs when the step's state is left, however it is left:
the executor (engine/executor.py) calls :meth:`StepBehaviour.terminate`, which
calls it, on every edge out of the step, a fault, a signal or an operator's
pre-emption included (py_trees' ``terminate``: the record of an end is never
missing).

A step class declares its shape for the compiler with :class:`StepSpec`:
sub-states (phases), the triggers between them, which triggers end the step,
which failures may be retried through a back-off phase, and per phase what
an operator command does there (:mod:`airo_mission.engine.preemption`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from pydantic import BaseModel

from airo_mission.backends.base import Command, SensorFrame
from airo_mission.engine.context import MissionContext, TickContext
from airo_mission.engine.preemption import Preempt, default_preempt
from airo_mission.engine.progress import Progress
from airo_mission.engine.status import Outcome, Status

__all__ = ["StepBehaviour", "StepSpec", "ProgressWatch", "PROGRESS_MIN_M", "PROGRESS_WINDOW_S"]

#: Odometry progress below this over PROGRESS_WINDOW_S counts as a stall.
PROGRESS_MIN_M = 0.005
PROGRESS_WINDOW_S = 1.0


@dataclass(frozen=True)
class StepSpec:
    """The state-machine shape of a step kind.

    ``phases``: sub-state names (empty: a plain state). ``internal``:
    ``(trigger, from_phase, to_phase)`` inside the step. ``success``: the
    trigger that ends the step well (to the next step). ``failures``: triggers
    that end the step badly (to ``aborted``). ``retryable``: ``(trigger,
    from_phase)`` failures that go to ``retry_phase`` while attempts remain,
    else to ``aborted``. ``preempt``: phase (``""`` for a plain step, ``"*"``
    for every phase) → command → :class:`Preempt` (what ``hold``, ``abort``,
    ``retry``, ``skip``, ``switch`` do there; the defaults are
    :func:`~airo_mission.engine.preemption.default_preempt`'s).
    """

    phases: tuple[str, ...] = ()
    internal: tuple[tuple[str, str, str], ...] = ()
    success: str = "done"
    failures: tuple[str, ...] = ("failed",)
    retryable: tuple[tuple[str, str], ...] = ()
    retry_phase: str | None = None
    preempt: Mapping[str, Mapping[str, Preempt]] = field(default_factory=dict)

    @property
    def retry_sources(self) -> frozenset[str]:
        """The phases whose failures back off (where a ``retry`` may start)."""
        return frozenset(src for _, src in self.retryable) if self.retry_phase else frozenset()


class StepBehaviour:
    """Base of every step kind's runtime behaviour (built-in or plugin).

    The step owns its attempt counter (:attr:`attempt`, 1-based): it starts
    at 1 when the step is entered, and a step with retries moves it on with
    :meth:`start_attempt`. Attempt starts and ends are events the step
    reports itself (``attempt_started`` / ``attempt_ended``).
    """

    Params: ClassVar[type[BaseModel]]
    kind: ClassVar[str] = "step"
    spec: ClassVar[StepSpec] = StepSpec()

    def __init__(self, params: Any, step_index: int, mission_ctx: MissionContext) -> None:
        self.params = params
        self.index = step_index
        self.mission_ctx = mission_ctx
        self.outcome: Outcome | None = None
        self.phase: str | None = None
        #: the current attempt (0 before the step is entered)
        self.attempt = 0
        #: a resumed run enters the step at this attempt (set before the first tick)
        self._resume_attempt: int | None = None
        #: how far a resumed run's step had got (read once by the step kinds that go on from there)
        self.progress: Progress | None = None
        #: the current attempt has started and not yet ended (its end is recorded exactly once)
        self._attempt_open = False

    # -- lifecycle -------------------------------------------------------------
    def enter(self, ctx: TickContext) -> None:
        """The step's state is entered: its first attempt (or a resumed run's attempt) begins."""
        self.outcome = None
        self.phase = None
        attempt, self._resume_attempt = self._resume_attempt or 1, None
        if self.progress is not None and self.progress.attempt_ended:
            self.attempt = attempt  # the record ended this attempt already (a retry's back-off goes on)
            return
        self.start_attempt(attempt, ctx)

    def enter_phase(self, phase: str, ctx: TickContext) -> None:
        """One of the step's sub-states is entered."""
        self.phase = phase
        self.outcome = None

    def update(self, frame: SensorFrame, ctx: TickContext) -> tuple[Status, Command]:
        raise NotImplementedError

    def exit(self, ctx: TickContext, status: Status) -> None:
        """The step's state is left (``status``: how it ended); its last attempt ends with it."""
        self.end_attempt(ctx, status is Status.SUCCESS)

    def terminate(self, ctx: TickContext, outcome: Outcome) -> None:
        """The executor ends the step with ``outcome`` (its own, a fault's, a signal's or the operator's)."""
        self.outcome = outcome
        self.exit(ctx, outcome.status)
        self.phase = None

    def preemption(self, command: str, phase: str | None) -> Preempt:
        """What ``command`` does in ``phase`` of this step (its kind's declaration, StepSpec.preempt)."""
        spec = type(self).spec
        return default_preempt(command, self.kind, phase, spec.retry_sources, spec.preempt)

    def can_retry(self) -> bool:
        """True while a failed attempt may be followed by another one."""
        return False

    def switch(self, ctx: TickContext, source: str) -> Outcome | None:
        """The operator's ``switch``: the outcome that takes the step on as a detection would (None: cannot)."""
        return None

    def can_switch(self) -> bool:
        return False

    def shift_time(self, dt_s: float) -> None:
        """A hold of ``dt_s`` ended: move the step's time anchors so its timers did not run meanwhile."""
        for value in vars(self).values():
            if isinstance(value, ProgressWatch):
                value.shift(dt_s)

    def resume_at(self, attempt: int, progress: Progress | None = None) -> None:
        """A resumed run enters this step at ``attempt``, ``progress`` into it (called before the first tick)."""
        self._resume_attempt = attempt
        self.progress = progress

    def resume_state(self) -> dict[str, Any] | None:
        """What a checkpoint keeps of this step's own state (JSON; None: nothing beyond the mission's own).

        A resumed attempt gets it back as ``Progress.state`` (:attr:`progress`), so it goes on with what
        the attempts before it decided (a T-branch's search window), not with the first attempt's.
        """
        return None

    def take_progress(self, phase: str | None = None) -> Progress | None:
        """The resumed progress if it is for ``phase`` (None: the plain step), once; later entries start afresh."""
        p = self.progress
        if p is None or p.phase != phase:
            return None
        self.progress = None
        return p

    def resumed_in(self, phase: str | None) -> tuple[Progress | None, float]:
        """:meth:`take_progress` and its ``done_m`` (0 when the phase is entered afresh)."""
        p = self.take_progress(phase)
        return p, (p.done_m if p is not None else 0.0)

    def ending(self, outcome: Outcome) -> tuple[str, str, bool]:
        """How the step ends with ``outcome``: (result, reason, retries exhausted)."""
        spec = type(self).spec
        if outcome.skipped:
            return "skipped", outcome.reason, False
        if outcome.event == spec.success:
            return "completed", outcome.reason, False
        if outcome.event in {t for t, _ in spec.retryable}:
            last = f"{outcome.event}: {outcome.reason}"
            return "aborted", f"retries exhausted after {self.attempt} attempt(s); last: {last}", True
        return "aborted", f"{outcome.event}: {outcome.reason}", False

    # -- attempts ------------------------------------------------------------------
    def start_attempt(self, attempt: int, ctx: TickContext) -> None:
        self.attempt = attempt
        self._attempt_open = True
        ctx.event("attempt_started", step=self.index, attempt=attempt)

    def end_attempt(self, ctx: TickContext, succeeded: bool, outcome: Outcome | None = None) -> None:
        """The current attempt ends with ``outcome`` (default: the step's; recorded once per attempt)."""
        if not self._attempt_open:
            return
        self._attempt_open = False
        outcome = outcome or self.outcome
        ctx.event(
            "attempt_ended",
            step=self.index,
            attempt=self.attempt,
            succeeded=succeeded,
            trigger=outcome.event if outcome is not None else "",
            reason=outcome.reason if outcome is not None else "",
        )

    # -- helpers for subclasses ---------------------------------------------------
    def succeed(self, event: str, reason: str = "") -> Status:
        self.outcome = Outcome(event, reason, Status.SUCCESS)
        return Status.SUCCESS

    def fail(self, event: str, reason: str) -> Status:
        self.outcome = Outcome(event, reason, Status.FAILURE)
        return Status.FAILURE

    def speed_mps(self, own: float | None = None) -> float:
        return own if own is not None else self.mission_ctx.speed_mps

    def torque_nm(self, own: float | None = None) -> float:
        return own if own is not None else self.mission_ctx.torque_nm


class ProgressWatch:
    """Stall detector on odometry: no ``min_m`` of progress in ``direction`` for ``window_s``.

    O(1): an anchor moves to the current point whenever the robot has made
    ``min_m`` of progress since it; a stall is the anchor being older than
    the window.
    """

    __slots__ = ("min_m", "window_s", "direction", "_t0", "_odo0")

    def __init__(
        self, min_m: float = PROGRESS_MIN_M, window_s: float = PROGRESS_WINDOW_S, direction: float = 1.0
    ) -> None:
        self.min_m = min_m
        self.window_s = window_s
        self.direction = direction
        self._t0 = math.nan
        self._odo0 = 0.0

    def reset(self, t_s: float, odometry_m: float, direction: float | None = None) -> None:
        self._t0 = t_s
        self._odo0 = odometry_m
        if direction is not None:
            self.direction = direction

    def shift(self, dt_s: float) -> None:
        """Time stood still for ``dt_s`` (an operator's hold): the window starts that much later."""
        self._t0 += dt_s

    def stalled(self, t_s: float, odometry_m: float) -> bool:
        if self._t0 != self._t0:  # NaN: first call
            self.reset(t_s, odometry_m)
            return False
        if (odometry_m - self._odo0) * self.direction >= self.min_m:
            self._t0 = t_s
            self._odo0 = odometry_m
            return False
        return t_s - self._t0 >= self.window_s - 1e-9
