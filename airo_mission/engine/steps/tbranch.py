"""``tbranch``: detect the junction from ψ2, switch to angle control, traverse, settle; retry.

Phases (sub-states of the step's state):

- ``approach``: TORQUE mode at τ3d, wheels at speed, the detector armed on
  entering (reset, then fed one sample per tick). A detection fires
  ``junction_detected``. Failures: ``missed_junction`` (odometry advanced
  ``search_m`` since arming with no trigger), ``approach_stalled`` (less than
  5 mm of progress in 1 s, e.g. pushing on the far wall). With ``arm_window_m``
  it is armed only in a window around the mapped edge, slower there (arming.py).
- ``traverse``: ANGLE mode, θ3d along eq. (17) timed from the trigger, wheels
  driving, for ``trajectory_duration_s(ω, periods)``; then ``traversed``.
  Failures: ``traverse_stalled`` (no progress in 1 s), ``tracking_error``
  (|θ3 − θ3d| over ``safety.max_tracking_error_deg`` for more than 0.5 s),
  ``joint_overload`` (|τ3| over TRAVERSE_TORQUE_FRACTION of
  ``safety.max_joint_torque_nm``: the links are blocked and the angle loop
  winds the torque up; caught before the safety limit turns it into a fault),
  ``attempt_timeout``.
- ``settle``: back to TORQUE mode until ``settle_m`` of odometry proves the
  traverse: ``settled`` ends the step. Failures: ``settle_stalled``,
  ``attempt_timeout``.
- ``backoff``: reverse ``backoff_m`` under TORQUE control, then
  ``backed_off`` → approach with the next attempt (detector re-armed with that
  attempt's adapted parameters). ``backoff_stalled`` aborts.

``timeout_s`` (the paper's "through a T-branch within 10 s") runs from the
trigger: the approach is bounded by ``search_m`` and the stall check instead.
``exit`` names the leg the robot leaves by; the robot bends along eq. (17)
unless the matching tee of the pipe (the k-th tbranch step ↔ the k-th tee)
is entered from the main line and left by the main line, in which case it
goes straight through: the traverse keeps torque control for the same time.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

from pydantic import BaseModel, ValidationError

from airo_mission.backends.base import Command, Mode, SensorFrame
from airo_mission.control.trajectory import cosine_angle_deg, trajectory_duration_s
from airo_mission.detection.base import Detector, detector_sample
from airo_mission.engine.context import MissionContext, TickContext
from airo_mission.engine.preemption import NOW, Preempt, after, refuse
from airo_mission.engine.retry import attempt_value
from airo_mission.engine.search_window import ApproachSearch, run_start_m
from airo_mission.engine.status import RUNNING, Outcome, Status
from airo_mission.engine.steps.arming import ArmWindow, arm_window, budget_params, noise_sigma_deg
from airo_mission.engine.steps.base import ProgressWatch, StepBehaviour, StepSpec
from airo_mission.errors import ConfigError
from airo_mission.mission.chainage import FeatureSpan, lay_out, tee_spans
from airo_mission.mission.model import THRESHOLD_FIELDS, TBranchParams, step_kind

__all__ = ["TBranchBehaviour", "TRACKING_GRACE_S", "TRAVERSE_TORQUE_FRACTION", "RETRYABLE"]

#: How long |θ3 − θ3d| may exceed the limit before the traverse counts as failed.
TRACKING_GRACE_S = 0.5
#: In angle control, |τ3| above this fraction of safety.max_joint_torque_nm means the
#: joint is blocked (a passing traverse on the simulator stays near |τ3d|, ~1 Nm).
TRAVERSE_TORQUE_FRACTION = 0.5


#: Why a retry, abort or skip waits for the traverse's end (measured on main 9709898: a back-off or an
#: abort-return started mid-trajectory reached 5.4-14 Nm against the 3.76 Nm limit within one tick).
IN_THE_OPENING = ("the head is in the side opening under angle control; backing out or driving on now "
                  "over-torques the joint, so it takes effect when the trajectory has finished")
#: What an operator command does in each phase (engine/preemption.py; docs/engine.md, "Pre-emption").
PREEMPT: dict[str, dict[str, Preempt]] = {
    "approach": {"switch": NOW},
    "traverse": {
        "hold": refuse("the joint is following the trajectory across the junction: hold after the traverse (settle)"),
        "retry": after(IN_THE_OPENING),
        "abort": after(IN_THE_OPENING),
        "skip": after(IN_THE_OPENING),
        "switch": refuse("already switched: the traverse is under way"),
    },
    "settle": {"switch": refuse("the junction is behind: the robot is settling after the traverse")},
    "backoff": {"switch": refuse("backing off for the next attempt: switch in its approach"),
                "retry": refuse("already backing off for the next attempt")},
}
#: ``switch`` at a tee the mission passes straight (``exit: main`` from the main line).
PASS_STRAIGHT_SWITCH = refuse("this tee is passed straight along the main line (exit: main): there is no turn to "
                              "switch into, the pipe map ends the approach past the tee")

RETRYABLE: tuple[tuple[str, str], ...] = (
    ("missed_junction", "approach"),
    ("approach_stalled", "approach"),
    ("traverse_stalled", "traverse"),
    ("tracking_error", "traverse"),
    ("joint_overload", "traverse"),
    ("attempt_timeout", "traverse"),
    ("settle_stalled", "settle"),
    ("attempt_timeout", "settle"),
)


class TBranchBehaviour(StepBehaviour):
    """The paper's automatic T-branch travel (section IV-C) with back-off and retry."""

    Params: ClassVar[type[TBranchParams]] = TBranchParams
    kind: ClassVar[str] = "tbranch"
    spec: ClassVar[StepSpec] = StepSpec(
        phases=("approach", "traverse", "settle", "backoff"),
        internal=(
            ("junction_detected", "approach", "traverse"),
            ("traversed", "traverse", "settle"),
            ("backed_off", "backoff", "approach"),
        ),
        success="settled",
        failures=("backoff_stalled",),
        retryable=RETRYABLE,
        retry_phase="backoff",
        preempt=PREEMPT,
    )

    def __init__(self, params: TBranchParams, step_index: int, mission_ctx: MissionContext) -> None:
        super().__init__(params, step_index, mission_ctx)
        self.policy = params.retry
        self.attempt_limit = params.retry.attempts
        #: the sequence number of the sensor frame the detector last took (a repeated frame is not a sample)
        self._sampled_seq: int | None = None
        self.torque = self.torque_nm(params.torque_nm)
        self.speed = self.speed_mps(params.speed_mps)
        #: the matching tee of the pipe map (the k-th tbranch step meets the k-th tee), None without a map
        self.tee = self._tee(mission_ctx)
        self.bend = self.tee is None or bool(self.tee.params.turns)
        #: a tee passed straight along the main line: no contact loss to detect, the map says where it ends
        self.pass_straight = self.tee is not None and not self.bend
        self.max_tracking_deg = mission_ctx.mission.safety.max_tracking_error_deg
        self.traverse_torque_nm = TRAVERSE_TORQUE_FRACTION * mission_ctx.mission.safety.max_joint_torque_nm
        self.drive_command = Command(Mode.TORQUE, torque_nm=self.torque, wheel_speed_mps=self.speed)
        # map-aware (docs/detection.md): armed only in a window around the mapped edge, slower inside it
        self.map_aware = params.arm_window_m is not None and self.tee is not None and not self.pass_straight
        slow = params.approach_speed_mps if self.map_aware else None
        self.window_speed_mps = self.speed if slow is None else min(self.speed, self.speed_mps(slow))
        self.window_command = Command(Mode.TORQUE, torque_nm=self.torque, wheel_speed_mps=self.window_speed_mps)
        self.window: ArmWindow | None = None
        self.armed = False
        self._reversed_m = 0.0
        self._backoff_from_m = 0.0
        #: a resumed attempt's state came back from its checkpoint (engine/resume.py, Progress.state)
        self._restored = False
        self.backoff_command = Command(Mode.TORQUE, torque_nm=self.torque, wheel_speed_mps=-self.speed)
        spec = mission_ctx.detector_override or params.detector
        # an override (replay, campaign sweeps) is taken as given: no per-attempt threshold
        self._adapt_threshold = mission_ctx.detector_override is None
        (self.detector_name, raw), = spec.items()
        self._detector_cls: type[Detector] = mission_ctx.detectors.get(self.detector_name)
        self._detector_params = [
            self._params_for(raw, attempt) for attempt in range(1, self.attempt_limit + 1)
        ]
        self.detector: Detector | None = None
        self.watch = ProgressWatch()
        self.last_failure = ""
        # per-phase state
        self.arm_m = 0.0
        #: the approach's expected edge (odometry) and where it stops searching, set on entering it
        self._approach_edge_m: float | None = None
        self._search_end_m = math.inf
        self.search = None if self.tee is None or self.pass_straight or mission_ctx.pipe is None else ApproachSearch(
            self.tee.start_m, run_start_m(lay_out(mission_ctx.pipe), self.tee), params.search_m)  # search_window.py
        self.trigger_s = 0.0
        self.start_m = 0.0
        self.backoff_target_m = 0.0
        self.duration_s = 0.0
        self.omega_rad_s = params.trajectory.omega_rad_s
        self._tracking_bad_since: float | None = None

    # -- configuration ------------------------------------------------------------
    def _tee(self, mission_ctx: MissionContext) -> FeatureSpan | None:
        """The pipe map's tee for this step (the k-th tbranch step ↔ the k-th tee), with its chainage."""
        pipe = mission_ctx.pipe
        if pipe is None:
            return None
        k = sum(1 for s in mission_ctx.mission.steps[: self.index] if step_kind(s) == "tbranch")
        tees = tee_spans(pipe)
        return tees[k] if k < len(tees) else None

    def _edge_m(self, ctx: TickContext) -> float | None:
        """Odometry where the head is expected at the tee's edge (odometry starts at the pipe's entry)."""
        return None if self.tee is None else ctx.entry_odometry_m + self.tee.start_m

    def _params_for(self, raw: dict[str, Any], attempt: int) -> BaseModel:
        data = dict(raw)
        fields = self._detector_cls.Params.model_fields
        for name in THRESHOLD_FIELDS if self._adapt_threshold else ():
            if name not in fields:
                continue
            default = data.get(name, fields[name].default)
            if default is not None:
                data[name] = attempt_value(self.policy, name, attempt, float(default))
        try:
            return self._detector_cls.Params.model_validate(data)
        except ValidationError as exc:
            msgs = "; ".join(
                f"{'.'.join(str(p) for p in e['loc']) or 'detector'}: {e['msg']}" for e in exc.errors()
            )
            raise ConfigError(
                f"step {self.index} (tbranch): detector '{self.detector_name}' attempt {attempt}: {msgs}"
            ) from None

    def detector_params(self, attempt: int) -> BaseModel:
        return self._detector_params[min(attempt, len(self._detector_params)) - 1]

    # -- lifecycle ------------------------------------------------------------------
    def enter(self, ctx: TickContext) -> None:
        super().enter(ctx)
        self.last_failure = ""
        if self.progress is not None:  # resumed: what the attempts so far decided, as the checkpoint kept it
            self._restore(self.progress.state or {}, ctx)

    def resume_state(self) -> dict[str, Any] | None:
        """The search window (moved by each failed attempt), the back-off's span and the reason it backs off."""
        return {"search": None if self.search is None else self.search.state(), "reversed_m": self._reversed_m,
                "backoff_from_m": self._backoff_from_m, "backoff_target_m": self.backoff_target_m,
                "last_failure": self.last_failure}

    def _restore(self, state: dict[str, Any], ctx: TickContext) -> None:
        """Back to a :meth:`resume_state` (none: an attempt 1 stopped before its first checkpoint, rebuilt)."""
        self._restored = bool(state)
        try:
            if state:
                self._reversed_m, self._backoff_from_m = float(state["reversed_m"]), float(state["backoff_from_m"])
                self.backoff_target_m, self.last_failure = float(state["backoff_target_m"]), str(state["last_failure"])
            if self.search is not None and isinstance(state.get("search"), dict):
                self.search.restore(state["search"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"step {self.index} (tbranch): damaged step_state in the checkpoint event: "
                              f"{type(exc).__name__}: {exc}") from None
        if self.search is not None and self.search.window is None:
            self.search.window = self.search.first(ctx.entry_odometry_m)

    def can_retry(self) -> bool:
        return self.attempt < self.attempt_limit

    def enter_phase(self, phase: str, ctx: TickContext) -> None:
        previous, ending = self.phase, self.outcome
        super().enter_phase(phase, ctx)
        resumed, done_m = self.resumed_in(phase)  # a resumed run goes on in this phase, done_m into it
        t, odo = ctx.t_s, ctx.odometry_m
        if phase == "approach":
            self._enter_approach(ctx, previous == "backoff", done_m, resumed is not None)
        elif phase == "traverse":  # resumed: the trajectory goes on from the joint held where it stopped
            self.trigger_s = t - (resumed.done_s if resumed is not None else 0.0)
            self.omega_rad_s = attempt_value(self.policy, "omega_rad_s", self.attempt, self.params.trajectory.omega_rad_s)
            if self.search is not None:
                self.search.trigger_m = odo - done_m
            self.duration_s = trajectory_duration_s(self.omega_rad_s, self.params.trajectory.periods)
            self._tracking_bad_since = None
            self.watch.reset(t, odo, 1.0)
        elif phase == "settle":
            self.start_m, self.trigger_s = odo - done_m, (t - resumed.done_s if resumed else self.trigger_s)
            self.watch.reset(t, odo, 1.0)
        elif phase == "backoff":
            self._enter_backoff(ctx, ending, resumed is not None, done_m)
        if phase != "approach":
            ctx.delta_psi2_deg = ctx.detector_statistic = math.nan

    def _enter_approach(self, ctx: TickContext, retry: bool, done_m: float = 0.0, resumed: bool = False) -> None:
        """A new approach (the next attempt after a back-off): this attempt's detector, ω and search window.

        ``done_m``: how far a resumed approach had got (it was armed that far back); a ``resumed`` one
        searches the window it had (restored), and backs up to it only if it was doing so.
        """
        t, odo = ctx.t_s, ctx.odometry_m
        if retry:
            self.start_attempt(self.attempt + 1, ctx)
            self._reversed_m += max(0.0, self._backoff_from_m - odo)
        params = self.detector_params(self.attempt)
        self.window = None
        if self.map_aware and self.tee is not None:
            self.window = arm_window(self.params.arm_window_m or 0.0, ctx.entry_odometry_m + self.tee.start_m,
                                     self.tee.start_m, 2.0 * self._reversed_m)
            if self.params.false_trigger_budget is not None:
                params = budget_params(self._detector_cls, params, self.params.false_trigger_budget, self.window,
                                       self.window_speed_mps, noise_sigma_deg(self.mission_ctx.mission),
                                       f"step {self.index} (tbranch): false_trigger_budget")
        self.detector = self._detector_cls(params)
        self.detector.reset()
        self.omega_rad_s = attempt_value(
            self.policy, "omega_rad_s", self.attempt, self.params.trajectory.omega_rad_s
        )
        self.arm_m = odo - done_m
        # where this approach gives up: with a pipe map the end of its search window (engine/search_window.py:
        # the odometry's uncertainty, re-anchored after each failed attempt), without one search_m from arming
        self._approach_edge_m = self._edge_m(ctx)
        end = self.arm_m + self.params.search_m if self.search is None else self.search.begin(
            odo, ctx.entry_odometry_m, retry=retry or resumed)
        self._search_end_m = end if self.window is None or self.window.end_m >= end else self.window.end_m
        backing = self.search is not None and self.search.backing_up(odo)  # the junction may be behind
        self.watch.reset(t, odo, -1.0 if backing else 1.0)
        self.armed = False
        if not backing and (self.window is None or odo >= self.window.start_m):
            self._arm(ctx, params)

    def _enter_backoff(self, ctx: TickContext, ending: Outcome | None, resumed: bool, done_m: float) -> None:
        """The attempt failed (``ending``, its outcome): it ends here; reverse to before the next window.

        A resumed back-off (``resumed``, ``done_m`` of it reversed) goes on: its attempt's failure and the
        ``retry`` are on record already, so the budget is not refilled and nothing is recorded twice.
        """
        odo = ctx.odometry_m
        backoff_m = attempt_value(self.policy, "backoff_m", self.attempt, self.policy.backoff_m)
        if not (resumed and self._restored):  # else to the target the back-off had: the window moved already
            self._backoff_from_m = odo + done_m
            self.backoff_target_m = self._backoff_from_m - backoff_m
            if self.search is not None:  # to before the next window, re-anchored on what this attempt saw
                self.backoff_target_m = min(self.backoff_target_m, self.search.failed(
                    self._backoff_from_m, self.last_failure.startswith("approach_stalled"),
                    2.0 * (self._reversed_m + backoff_m), ctx.entry_odometry_m))
        self.watch.reset(ctx.t_s, odo, -1.0)
        if self.detector is not None:
            self.detector.reset()
        if resumed:
            return
        self.end_attempt(ctx, False, ending)
        ctx.event("retry", step=self.index, failed_attempt=self.attempt, next_attempt=self.attempt + 1,
                  backoff_m=backoff_m, reason=self.last_failure)

    def _arm(self, ctx: TickContext, params: BaseModel) -> None:
        """Arm the detector now (on entering the approach, or the window): the ``detector_armed`` event."""
        assert self.detector is not None
        self.detector.reset()
        self.armed = True
        self._sampled_seq = None  # a new arming: the next frame is the detector's first sample
        extra = {} if self.window is None else self.window.as_event()
        ctx.event("detector_armed", step=self.index, attempt=self.attempt, detector=self.detector_name,
                  params=params.model_dump(), **extra)

    def exit(self, ctx: TickContext, status: Status) -> None:
        super().exit(ctx, status)
        ctx.delta_psi2_deg = ctx.detector_statistic = math.nan

    def preemption(self, command: str, phase: str | None) -> Preempt:
        if command == "switch" and self.pass_straight:
            return PASS_STRAIGHT_SWITCH
        return super().preemption(command, phase)

    def can_switch(self) -> bool:
        return self.phase == "approach" and not self.pass_straight

    def switch(self, ctx: TickContext, source: str) -> Outcome | None:
        """The operator saw the junction: into angle control now, recorded as a detection by ``operator``."""
        if not self.can_switch():
            return None
        ctx.event("detection", step=self.index, attempt=self.attempt, detector="operator", statistic=None,
                  delta_psi2_deg=None, source=source)
        return Outcome("junction_detected", f"switched by the operator ({source}) at {ctx.odometry_m:.3f} m")

    def shift_time(self, dt_s: float) -> None:
        super().shift_time(dt_s)
        self.trigger_s += dt_s  # attempt_timeout counts from the trigger, without the hold

    def fail(self, event: str, reason: str) -> Status:
        self.last_failure = f"{event}: {reason} (attempt {self.attempt}/{self.attempt_limit})"
        return super().fail(event, reason)

    # -- per tick -------------------------------------------------------------------
    def update(self, frame: SensorFrame, ctx: TickContext) -> tuple[Status, Command]:
        phase = self.phase
        if phase == "approach":
            return self._approach(frame, ctx)
        if phase == "traverse":
            return self._traverse(frame, ctx)
        if phase == "settle":
            return self._settle(frame, ctx)
        return self._backoff(frame, ctx)

    def _approach(self, frame: SensorFrame, ctx: TickContext) -> tuple[Status, Command]:
        assert self.detector is not None
        odo = frame.odometry_m
        edge = self._approach_edge_m
        if self.pass_straight and edge is not None and self.tee is not None:
            return self._pass_tee(odo, edge, self.tee.length_m, ctx)
        if self.search is not None and self.search.reposition_m is not None:  # backing up to the window's start
            if self.search.backing_up(odo):
                stalled = self.watch.stalled(ctx.t_s, odo)
                return (self.fail("approach_stalled", f"no progress for 1 s at {odo:.3f} m backing up to the window")
                        if stalled else RUNNING), self.backoff_command
            self.watch.reset(ctx.t_s, odo, 1.0)
            if self.window is None:
                self._arm(ctx, self.detector.params)
        window = self.window
        command = self.drive_command
        if window is not None:
            if not self.armed:
                if odo < window.start_m:  # before the window: drive on, the detector sees nothing
                    if self.watch.stalled(ctx.t_s, odo):
                        return (self.fail("approach_stalled", f"no odometry progress for 1 s at {odo:.3f} m before "
                                          "the arming window"), command)
                    return RUNNING, command
                self._arm(ctx, self.detector.params)
            command = self.window_command
        return self._search(frame, ctx, command)

    def _search(self, frame: SensorFrame, ctx: TickContext, command: Command) -> tuple[Status, Command]:
        """The armed detector's sample of this tick: a detection, a missed junction, a stall, or on."""
        assert self.detector is not None
        odo, window = frame.odometry_m, self.window
        # only a new measurement: a host that missed a JointState reads the last one again (same seq), and a
        # moving average fed it twice triggers a tick off (docs/can-protocol.md, "Timing, resolution ...")
        detection = None
        if frame.seq != self._sampled_seq:
            self._sampled_seq = frame.seq
            detection = self.detector.update(detector_sample(ctx.t_s, frame.psi1_deg, frame.psi2_deg, ctx.tau3_nm,
                                                             odo))
        ctx.delta_psi2_deg = getattr(self.detector, "delta_psi2_deg", math.nan)
        ctx.detector_statistic = getattr(self.detector, "statistic", math.nan)
        if detection is not None:
            ctx.event("detection", step=self.index, attempt=self.attempt, detector=detection.detector,
                      statistic=detection.statistic, delta_psi2_deg=detection.delta_psi2_deg)
            reason = f"{detection.detector}: statistic {detection.statistic:.3f} at {odo:.3f} m"
            return self.succeed("junction_detected", reason), command
        window_end = self._search_end_m  # set on entering the approach
        if odo >= window_end - 1e-12:
            if window is not None:
                ctx.event("detector_disarmed", step=self.index, attempt=self.attempt, reason="window_left")
            what = f"search_m {self.params.search_m} m" if window is None else "the arming window"
            return self.fail("missed_junction", f"no trigger within {what} (up to {window_end:.3f} m)"), command
        if self.watch.stalled(ctx.t_s, odo):
            return (
                self.fail("approach_stalled", f"no odometry progress for 1 s at {odo:.3f} m during the approach"),
                command,
            )
        return RUNNING, command

    def _pass_tee(self, odo: float, edge_m: float, length_m: float, ctx: TickContext) -> tuple[Status, Command]:
        """A tee passed straight: drive on until the pipe map says the head is past its far edge."""
        if odo >= edge_m + length_m:  # the head is past the side opening, along the main line
            reason = f"passed the tee along the main line at {odo:.3f} m (pipe map: {edge_m:.3f} m)"
            return self.succeed("junction_detected", reason), self.drive_command
        if self.watch.stalled(ctx.t_s, odo):
            return (self.fail("approach_stalled", f"no odometry progress for 1 s at {odo:.3f} m passing the tee"),
                    self.drive_command)
        return RUNNING, self.drive_command

    def _traverse(self, frame: SensorFrame, ctx: TickContext) -> tuple[Status, Command]:
        t = ctx.t_s
        elapsed_s = t - self.trigger_s
        if self.pass_straight:
            return self.succeed("traversed", "straight through: no bend"), self.drive_command
        if elapsed_s >= self.duration_s - 1e-9:
            return self.succeed("traversed", f"trajectory done after {elapsed_s:.2f} s"), self.drive_command
        if elapsed_s > self.params.timeout_s:
            return self.fail("attempt_timeout", f"{elapsed_s:.1f} s since the trigger"), self.drive_command
        if not self.bend:
            command = self.drive_command
        else:
            tr = self.params.trajectory
            theta3d = cosine_angle_deg(elapsed_s, tr.alpha_deg, tr.beta_deg, self.omega_rad_s)  # eq. (17)
            command = Command(Mode.ANGLE, torque_nm=self.torque, angle_deg=theta3d, wheel_speed_mps=self.window_speed_mps)
            if abs(ctx.tau3_nm) > self.traverse_torque_nm:
                return (
                    self.fail(
                        "joint_overload",
                        f"|tau3| = {abs(ctx.tau3_nm):.2f} Nm over {self.traverse_torque_nm:.2f} Nm in angle "
                        "control: the joint is blocked",
                    ),
                    self.backoff_command,
                )
            if abs(ctx.theta3_deg - theta3d) > self.max_tracking_deg:
                if self._tracking_bad_since is None:
                    self._tracking_bad_since = t
                elif t - self._tracking_bad_since > TRACKING_GRACE_S:
                    return (
                        self.fail(
                            "tracking_error",
                            f"|theta3 - theta3d| = {abs(ctx.theta3_deg - theta3d):.1f} deg over "
                            f"{self.max_tracking_deg} deg for more than {TRACKING_GRACE_S} s",
                        ),
                        command,
                    )
            else:
                self._tracking_bad_since = None
        if self.watch.stalled(t, frame.odometry_m):
            return self.fail("traverse_stalled", "no odometry progress for 1 s in the traverse"), command
        return RUNNING, command

    def _settle(self, frame: SensorFrame, ctx: TickContext) -> tuple[Status, Command]:
        odo = frame.odometry_m
        if odo - self.start_m >= self.params.settle_m:
            return self.succeed("settled", f"{odo - self.start_m:.3f} m past the traverse"), self.drive_command
        elapsed_s = ctx.t_s - self.trigger_s
        if elapsed_s > self.params.timeout_s:
            return self.fail("attempt_timeout", f"{elapsed_s:.1f} s since the trigger"), self.drive_command
        if self.watch.stalled(ctx.t_s, odo):
            return self.fail("settle_stalled", "no odometry progress for 1 s after the traverse"), self.drive_command
        return RUNNING, self.drive_command

    def _backoff(self, frame: SensorFrame, ctx: TickContext) -> tuple[Status, Command]:
        odo = frame.odometry_m
        if odo <= self.backoff_target_m:
            return self.succeed("backed_off", f"reversed to {odo:.3f} m"), self.backoff_command
        if self.watch.stalled(ctx.t_s, odo):
            return self.fail("backoff_stalled", "no odometry progress for 1 s while backing off"), self.backoff_command
        return RUNNING, self.backoff_command
