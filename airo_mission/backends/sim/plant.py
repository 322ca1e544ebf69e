"""The plant: where the robot is in the pipe network and what its joint does.

State: head position along the network's path [m] (0 = start of the first
segment), roll around the pipe axis, the displacement the wheel encoders count
(the true travel differs by the drive's wheel slip, :mod:`.slip`), and per
tee the contact state of the head. The joint side θ3 follows from the motor side θ3in:

* *constrained* (the normal case, wheels on both walls): the pipe fixes θ3 to
  the straight-pipe posture, moved by the rubber: by the contact-loss step
  Δθ3(t) of :mod:`.step_model` and by a small compliance to τ3 (a harder
  push deflects the rubber more), so the torque loop and the step interact;
* *free* (passing a tee in angle mode): θ3 = θ3in − τload/Ke, the joint
  follows the motor.

Not modelled: the posture inside bends (ψ2 keeps its straight value there),
the robot's own length when it turns (the exit leg starts under the head),
the head's roll at a tee (assumed aligned with the tee plane), dynamics of
the wheels (the drive follows its speed command at once).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from airo_mission.backends.sim.as_built import true_straight_lengths
from airo_mission.backends.sim.bend_load import clearance_lag_deg, static_bend_load_nm
from airo_mission.backends.sim.contact_loss import Reading
from airo_mission.backends.sim.course_geometry import TeeConditions, tee_conditions
from airo_mission.backends.sim.options import AsBuiltError
from airo_mission.backends.sim.rubber import joint_angle_change_deg, rubber_deflection_m
from airo_mission.backends.sim.step_model import StepCurve, build_step_curve
from airo_mission.backends.sim.traction import (
    SurfaceFriction,
    head_presses_a_wall,
    nominal_frictions,
    pressing_normal_force_n,
    tee_normal_force_n,
)
from airo_mission.backends.sim.traverse import TraverseDecision, allowed_travel_m, decide_traverse
from airo_mission.mission.pipe import PipeBend, PipeNetwork, PipeStraight, PipeTee
from airo_mission.robot.geometry import straight_posture
from airo_mission.robot.params import RobotParams
from airo_mission.robot.turn_path import FrontPairPath, required_bend_deg

__all__ = ["Plant", "Span", "BEND_ROLL_TOLERANCE_DEG", "ROLL_RATE_MAX_DEG_S", "ENDLESS_PIPE_M"]

BEND_ROLL_TOLERANCE_DEG = 20.0
"""How far the bending plane may be off a bend's plane for the robot to pass it."""
ROLL_RATE_MAX_DEG_S = 30.0
ENDLESS_PIPE_M = 1.0e6
DETECTION_TIME_S = 0.2
"""Ground truth reports the Δψ2 step reached this long after the sphere left the edge (the paper's horizon)."""
BEND_START_DEG = 0.0
"""How far past its straight-pipe angle the middle joint must bend for the head to start turning."""


@dataclass
class Span:
    """One segment laid out along the path."""

    index: int
    kind: str
    start_m: float
    length_m: float
    params: Any
    cond: TeeConditions | None = None
    curve: StepCurve | None = None
    # per-tee state
    lost_at_t_s: float | None = None
    done: bool = False
    through: bool = False
    normal_force_n: float = 0.0
    """A wheel pair's normal force at this tee once the head's support is gone (traction)."""
    curves: dict[float, StepCurve] = field(default_factory=dict)

    @property
    def end_m(self) -> float:
        return self.start_m + self.length_m


def _wrap_deg(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


class Plant:
    """Robot in a pipe network; advanced by the backend one host period at a time."""

    def __init__(
        self, pipe: PipeNetwork | None, robot: RobotParams, torque_ref_nm: float, reading: Reading = "held",
        friction: SurfaceFriction | None = None, as_built: AsBuiltError | None = None,
    ) -> None:
        self.robot = robot
        self.friction = friction
        """μ per traverse (None: the robot's nominal friction coefficient every time)."""
        self.reading: Reading = reading
        self.diameter_m = pipe.inner_diameter_m if pipe is not None else 0.104
        self.posture = straight_posture(robot, torque_ref_nm, self.diameter_m)
        self.pair_normal_force_n = pressing_normal_force_n(robot, torque_ref_nm, self.diameter_m)
        self.torque_ref_nm = torque_ref_nm
        self.spans: list[Span] = []
        true_lengths = true_straight_lengths(pipe, as_built) if pipe is not None else {}
        """The straights as built (:mod:`.as_built`); the engine keeps the map."""
        s = 0.0
        for i, seg in (pipe.features if pipe is not None else [(0, PipeStraight.model_construct(length_m=ENDLESS_PIPE_M, inclination_deg=0.0))]):
            if isinstance(seg, PipeStraight):
                span = Span(i, "straight", s, true_lengths.get(i, seg.length_m), seg)
            elif isinstance(seg, PipeBend):
                span = Span(i, "bend", s, math.radians(seg.angle_deg) * seg.radius_m, seg)
            else:
                assert isinstance(seg, PipeTee)
                cond = tee_conditions(seg, robot, self.diameter_m)
                span = Span(i, "tee", s, cond.opening_m, seg, cond)
                span.normal_force_n = tee_normal_force_n(cond, robot, torque_ref_nm, self.diameter_m)
            self.spans.append(span)
            s += span.length_m
        self.length_m = s
        self.head_m = 0.0
        self.roll_deg = 0.0
        self.displacement_m = 0.0
        self.speed_mps = 0.0
        """The commanded speed times the drive's slip over the last move that drove (a jam does not lower it)."""
        self.jammed = False
        self.jam_reason = ""
        self.traversing: Span | None = None
        self.pending: Span | None = None
        self._pending_switch: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.active: Span | None = None  # tee whose opening the head is over
        self.clearance_lag_deg = clearance_lag_deg(robot, self.diameter_m)
        self.required_bend_deg = required_bend_deg(robot, self.diameter_m)
        """The middle-joint angle the trajectory must reach for the front pair to enter an exit leg."""
        self.front_path = FrontPairPath(robot, self.diameter_m) if robot.swept_turn_model else None
        """The front pair's swept path, checked while the joint bends (the swept turn model only)."""
        self._peak_theta3_deg = 0.0
        self._last_angle_cmd_deg: float | None = None
        self._peak_angle_cmd_deg = -math.inf
        self.roll_rng: Any = None
        """Generator of the per-attempt roll error (set by the backend only when the profile has a spread)."""
        self.contact_losses: list[dict[str, Any]] = []
        self.traverses: list[dict[str, Any]] = []
        self._compliance()

    def _compliance(self) -> None:
        """dθ3/dτ3 of the constrained joint [deg/Nm] from the rubber at the working load."""
        r = self.robot
        arm = r.link3_length_m * math.sin(math.radians(self.posture.phi3_deg))
        n_ref = max(1.0, -self.torque_ref_nm / arm + 20.0)
        dn = 0.5
        dd = rubber_deflection_m(n_ref + dn, r) - rubber_deflection_m(n_ref, r)
        dth = joint_angle_change_deg(dd, dd, r)
        self.compliance_deg_per_nm = dth / dn / arm
        self._cke = self.compliance_deg_per_nm * r.sea_stiffness_nm_per_deg

    def curve_for(self, span: Span, speed_mps: float) -> StepCurve:
        """The tee's Δθ3(t) for the speed at which the head reaches the edge (cached)."""
        assert span.cond is not None
        key = round(speed_mps, 4)
        curve = span.curves.get(key)
        if curve is None:
            curve = build_step_curve(
                span.cond, self.robot, self.torque_ref_nm, key, self.reading, pipe_diameter_m=self.diameter_m
            )
            span.curves[key] = curve
        return curve

    # ------------------------------------------------------------ joint side

    def constrained_theta3(self, theta3in_deg: float, step_deg: float) -> float:
        """θ3 held by the pipe: posture + step + compliance·(τ3 − τref), solved for τ3 = Ke(θ3in − θ3)."""
        c = self.compliance_deg_per_nm
        base = self.posture.theta3_deg + step_deg - c * self.torque_ref_nm
        return (base + self._cke * theta3in_deg) / (1.0 + self._cke)

    @property
    def joint_free(self) -> bool:
        return self.traversing is not None or self.pending is not None

    def free_load_nm(self, torque_nm: float) -> float:
        """Torque the joint carries while it bends through a tee [Nm] (:func:`.bend_load.static_bend_load_nm`).

        A share of the pressing torque (the wheels stay pressed on the walls)
        plus the gravity moment of links 3 and 4 about the middle joint in the
        bending plane, the term (M3·Lg3 + M4·L3)·g·sin(φ3 + γ) of eq. (10):
        bending the front up against gravity (course D) makes the joint lag
        its trajectory, bending it down (course E) helps. The inertial part
        (I34·θ̈3 ≤ 0.03 Nm at ω = 1.6 rad/s) is left out here; the motor's
        torque-speed line in the firmware is what limits a fast bend.
        """
        tee = self.pending or self.traversing
        return static_bend_load_nm(tee.cond if tee is not None else None, self.robot, torque_nm)

    def step_deg_at(self, t_s: float) -> float:
        """Δθ3 from the contact loss in progress at time ``t_s`` (0 with the head in contact)."""
        a = self.active
        if a is None or a.lost_at_t_s is None or a.curve is None:
            return 0.0
        return a.curve.at(t_s - a.lost_at_t_s)

    def step_changing(self, t_s: float) -> bool:
        a = self.active
        return a is not None and a.lost_at_t_s is not None and a.curve is not None and t_s - a.lost_at_t_s < a.curve.settle_s

    def span_at(self, s_m: float) -> Span:
        for sp in self.spans:
            if s_m < sp.end_m:
                return sp
        return self.spans[-1]

    # ------------------------------------------------------------ angle-mode switch

    def on_angle_mode(self, t_s: float, odometry_m: float) -> None:
        """The firmware just switched to angle control (see :mod:`.traverse`).

        Before the contact loss it is a false trigger (the robot jams at once).
        Otherwise the traverse is *pending*: the joint bends freely and the
        outcome is decided when the joint has bent :data:`BEND_START_DEG` past
        its straight-pipe angle (the head starts turning into the exit leg),
        from where the head is then.
        """
        tee = self.active
        if tee is None:
            tee = next((sp for sp in self.spans if sp.kind == "tee" and not sp.done and sp.end_m > self.head_m), None)
        if tee is None or tee.cond is None or tee.lost_at_t_s is None:
            self._record(tee.index if tee is not None else -1, t_s, False, "false_trigger", None, odometry_m)
            self._jam("false_trigger")
            return
        self.pending = tee
        self._pending_switch = (t_s, self.head_m - tee.start_m, odometry_m)

    def _rolled_off(self, cond: TeeConditions) -> bool:
        """The bending plane is rolled too far off the tee's plane for the head to take the branch.

        Only the calibrated profile has a roll spread (``roll_misalignment_sigma_deg``;
        0 in the derived one, and then nothing is drawn). It acts where nothing
        guides the head — no wall in front to press on — and the entry leg is
        not vertical: there gravity's moment about the pipe axis on the bent
        front body rolls the robot, while in a vertical leg it has no such
        moment. The tolerance is the bends' (BEND_ROLL_TOLERANCE_DEG).
        """
        sigma = self.robot.roll_misalignment_sigma_deg
        if sigma <= 0.0 or self.roll_rng is None or head_presses_a_wall(cond):
            return False
        if abs(cond.entry_climb_sin) >= math.sin(math.radians(45.0)):
            return False
        return abs(float(self.roll_rng.normal(0.0, sigma))) > BEND_ROLL_TOLERANCE_DEG

    def update_pending(self, theta3_deg: float) -> None:
        """Decide a pending traverse once the joint bends or the head is past the allowed travel."""
        tee = self.pending
        if tee is None or tee.cond is None:
            return
        past = self.head_m - tee.start_m
        if theta3_deg < self.posture.theta3_deg + BEND_START_DEG and past <= allowed_travel_m(tee.cond):
            return
        mus = self.friction.draw_materials(self.robot) if self.friction is not None else nominal_frictions(self.robot)
        decision = decide_traverse(tee.cond, past, self.robot, mus, tee.normal_force_n, self.torque_ref_nm)
        if decision.passed and self._rolled_off(tee.cond):
            decision = TraverseDecision(False, "roll")
        t_switch, past_switch, odo = self._pending_switch
        limit = allowed_travel_m(tee.cond) if self.front_path is None else None  # swept: judged while bending
        self._record(tee.index, t_switch, decision.passed, decision.reason, past_switch, odo, past, mus.wheel, limit)
        self.pending = None
        if decision.passed:
            self.traversing = tee
            self._last_angle_cmd_deg = None
        else:
            self._jam(decision.reason)

    def update_traversing(self, theta3d_deg: float, theta3_deg: float) -> None:
        """A passing traverse jams when the joint falls too far behind its bend (:mod:`.bend_load`).

        Checked while the commanded angle rises (the head turning through the
        opening): lagging more than :func:`.bend_load.clearance_lag_deg`, the
        head meets the opening's wall instead of entering the exit leg. When
        the command turns down below :attr:`required_bend_deg` (its peak
        α + β too small), the front pair never entered the exit leg: the
        traverse fails as ``infeasible`` (:mod:`airo_mission.robot.turn_path`).
        In the swept turn model it fails ``late`` when the front pair reaches
        the mouth's far edge before the bend (its largest true angle so far)
        has lifted it into the exit leg (:class:`~airo_mission.robot.turn_path.FrontPairPath`).
        """
        tee = self.traversing
        last, self._last_angle_cmd_deg = self._last_angle_cmd_deg, theta3d_deg
        if tee is None or last is None:
            self._peak_angle_cmd_deg, self._peak_theta3_deg = theta3d_deg, theta3_deg
            return
        self._peak_angle_cmd_deg = max(self._peak_angle_cmd_deg, theta3d_deg)
        self._peak_theta3_deg = max(self._peak_theta3_deg, theta3_deg)  # the front pair, once in, stays in
        if self.front_path is not None and self.front_path.passed_mouth(self.head_m - tee.start_m, self._peak_theta3_deg):
            self._fail_traverse(tee, "late")  # the front pair reached the far edge before the bend lifted it in
        elif theta3d_deg < last and self._peak_angle_cmd_deg < self.required_bend_deg:
            # past the trajectory's peak without the bend the front pair needs (robot/turn_path.py)
            self._fail_traverse(tee, "infeasible")
        elif theta3d_deg > last and theta3d_deg - theta3_deg > self.clearance_lag_deg:
            self._fail_traverse(tee, "tracking")

    def _fail_traverse(self, tee: Span, reason: str) -> None:
        """A traverse judged passed at the switch fails on the way: its record says why, the robot jams."""
        rec = next((t for t in reversed(self.traverses) if t["tee_index"] == tee.index), None)
        if rec is not None:
            rec["passed"], rec["reason"] = False, reason
        self.traversing = None
        self._jam(reason)

    def on_angle_mode_end(self) -> None:
        """Angle control ended: a passing traverse leaves the robot in the exit leg."""
        if self.pending is not None:
            t_switch, past_switch, odo = self._pending_switch
            self._record(self.pending.index, t_switch, False, "aborted", past_switch, odo)
            self.pending = None
        tee = self.traversing
        if tee is not None:
            tee.done = True
            self.head_m = max(self.head_m, tee.end_m)
            self.active = None
            self.traversing = None
        if self.jammed and self.jam_reason == "false_trigger":
            self.jammed = False

    def _record(
        self, tee_index: int, t_s: float, passed: bool, reason: str, past_m: float | None,
        odometry_m: float, turn_past_m: float | None = None, friction: float | None = None,
        late_limit_m: float | None = None,
    ) -> None:
        """One traverse's ground truth; ``late_limit_m``: the allowed travel its turn start was judged by (window model)."""
        self.traverses.append({
            "tee_index": tee_index, "t_s": t_s, "passed": passed, "reason": reason,
            "switch_distance_past_loss_m": past_m, "turn_distance_past_loss_m": turn_past_m,
            "odometry_m": odometry_m, "friction": friction,
            "late_limit_m": late_limit_m, "speed_mps": self.speed_mps,
        })

    def _jam(self, reason: str) -> None:
        self.jammed = True
        self.jam_reason = reason

    # ------------------------------------------------------------ motion

    def move(
        self, t0_s: float, dt_s: float, speed_mps: float, roll_rate_deg_s: float, odometry_m: float,
        slip_fraction: float = 0.0,
    ) -> float:
        """Drive for ``dt_s`` at ``speed_mps``; returns the distance the wheel encoders count (signed).

        The head really moves ``speed_mps·dt_s·(1 + slip_fraction)`` (see
        :mod:`.slip`), cut short by a jam, a stall at a bend or a wall; the
        encoders count the distance really covered divided by (1 + ε), so
        odometry stops when the robot is blocked (as before) but otherwise
        differs from the true travel by the drive's slip.
        """
        rate = max(-ROLL_RATE_MAX_DEG_S, min(ROLL_RATE_MAX_DEG_S, roll_rate_deg_s))
        if rate:
            self.roll_deg = _wrap_deg(self.roll_deg + rate * dt_s)
        if speed_mps == 0.0:
            return 0.0
        scale = 1.0 + slip_fraction
        true_speed_mps = speed_mps * scale
        self.speed_mps = true_speed_mps
        old = self.head_m
        new = old + true_speed_mps * dt_s
        if speed_mps > 0.0:
            new = self._forward_limit(old, new)
        else:
            new = max(new, -1.0)
        self.head_m = new
        if new != old:
            self._contact_events(old, new, t0_s, true_speed_mps, odometry_m, scale)
        return (new - old) / scale

    def _forward_limit(self, old: float, new: float) -> float:
        if self.jammed:
            return old
        limit = self.length_m
        for sp in self.spans:
            if sp.end_m <= old and not (sp.kind == "tee" and sp.through):
                continue
            if sp.start_m > new:
                break
            span_limit = self._span_limit(sp, old)
            # a tee the head went straight past puts it on the main line, off the path: no end of pipe there
            limit = ENDLESS_PIPE_M if span_limit == ENDLESS_PIPE_M else min(limit, span_limit)
        return max(old, min(new, limit))

    def _span_limit(self, sp: Span, old: float) -> float:
        """How far the head may go because of span ``sp`` (inf: no limit from it; ENDLESS_PIPE_M: off the path)."""
        if sp.kind == "bend":
            off_plane = abs(_wrap_deg(self.roll_deg - sp.params.plane_deg)) > BEND_ROLL_TOLERANCE_DEG
            return sp.start_m if old <= sp.start_m and off_plane else math.inf
        if sp.kind != "tee" or sp.cond is None or sp.done or not sp.cond.turns or self.traversing is sp:
            return math.inf
        if sp.cond.wall_in_front:
            return sp.start_m + sp.cond.stall_m
        return ENDLESS_PIPE_M if sp.through else math.inf  # on the main line past the tee, off the path

    def _contact_events(
        self, old: float, new: float, t0_s: float, v: float, odometry_m: float, scale: float = 1.0
    ) -> None:
        """Contact lost/restored at the tees the head crossed (``v`` true speed, ``scale`` = true/encoder)."""
        for sp in self.spans:
            if sp.kind != "tee" or sp.cond is None or not sp.cond.turns:
                continue
            if sp.done:
                self._backed_out(sp, new)
                continue
            edge = sp.start_m
            if old < edge <= new and sp.lost_at_t_s is None:
                self._contact_lost(sp, t0_s + (edge - old) / v, abs(v), odometry_m + (edge - old) / scale)
            elif new < edge and (sp.lost_at_t_s is not None or sp.through):
                self._contact_restored(sp)
            if self._missed_branch(sp, new):
                sp.through = True  # missed the branch: on along the main line, head on the far wall
                if self.active is sp:
                    self.active = None

    def _backed_out(self, sp: Span, new: float) -> None:
        """Reversing out of a tee's exit leg: with the head back before the opening, the tee is ahead again.

        The articulated body retraces its path when it reverses, so a robot that
        took the branch and backs off (an operator's ``retry`` after the traverse,
        a ``return`` step) is in the entry leg again once the head is behind the
        opening's near edge, and a new approach meets the same contact loss.
        """
        if new < sp.start_m:
            sp.done = False
            self._contact_restored(sp)

    def _contact_lost(self, sp: Span, t_loss_s: float, speed_mps: float, distance_m: float) -> None:
        """The head's centre reached the opening's edge: the step curve for this speed starts."""
        sp.lost_at_t_s = t_loss_s
        self.active = sp
        sp.curve = self.curve_for(sp, speed_mps)
        step = sp.curve.at(min(sp.curve.release_s, sp.curve.settle_s) + DETECTION_TIME_S)
        self.contact_losses.append({"t_s": t_loss_s, "distance_m": distance_m, "tee_index": sp.index,
                                    "delta_psi2_deg": step * self.robot.pot2_gear_ratio})

    def _contact_restored(self, sp: Span) -> None:
        """Head back before the opening: contact restored, a new attempt can start."""
        sp.lost_at_t_s = None
        sp.through = False
        if self.active is sp:
            self.active = None
        if self.jammed and self.jam_reason != "false_trigger":
            self.jammed = False

    def _missed_branch(self, sp: Span, new: float) -> bool:
        """The head passed the whole opening with no traverse under way (nothing in front to stop it)."""
        assert sp.cond is not None
        if sp.cond.wall_in_front or sp.through or sp.lost_at_t_s is None:
            return False
        return self.traversing is not sp and self.pending is not sp and new >= sp.start_m + sp.cond.missed_m

    def segment_index(self) -> int:
        for sp in self.spans:
            if sp.kind == "tee" and sp.through:
                return sp.index
        return self.span_at(self.head_m).index
