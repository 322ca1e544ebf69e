"""The robot's limits on a mission's values: speeds, joint torques, the eq. (17) trajectory.

The schema cannot say that 0.1 m/s is too fast: that depends on the robot
the mission names (and its ``robot_overrides``). These checks run on every
part of the mission that validated, and on the numbers a rejected step still
gives, so one ``validate`` reports every error of the file.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

from pydantic import BaseModel

from airo_mission.mission.model import (
    THRESHOLD_FIELDS,
    BendParams,
    ControlDefaults,
    PluginStep,
    ReturnParams,
    Safety,
    StraightParams,
    TBranchParams,
    step_kind,
    step_params,
)
from airo_mission.mission.parts import WrittenLimits, finite_number
from airo_mission.mission.positions import PathT
from airo_mission.mission.units import range_advice
from airo_mission.robot.params import RobotParams

__all__ = ["Reporter", "check_limits", "finite_number", "fmt_number"]


class Reporter(Protocol):
    """Where an error goes: the checks' report, positioned at ``path`` in the file."""

    def at(self, path: PathT, message: str, *, key: bool = False) -> None: ...


def fmt_number(x: float) -> str:
    return f"{x:g}"


def _speed(path: PathT, speed: float | None, max_speed: float, rep: Reporter) -> None:
    if speed is not None and speed > max_speed:
        hint = range_advice(str(path[-1]), speed, max_speed)
        rep.at(path, f"speed {fmt_number(speed)} m/s is over the robot's maximum "
               f"of {fmt_number(max_speed)} m/s (max_speed_mps)" + (f" ({hint})" if hint else ""))


def _joint_span(path: PathT, alpha_deg: float, beta_deg: float, robot: RobotParams, rep: Reporter) -> None:
    """θ3 = −α·cos(ωt) + β (eq. 17) spans [β−α, β+α]; both ends must be reachable."""
    top = alpha_deg + beta_deg
    bottom = beta_deg - alpha_deg
    if top > robot.middle_joint_max_deg:
        rep.at(path, f"alpha_deg + beta_deg = {fmt_number(top)}° is beyond the middle "
               f"joint's range (middle_joint_max_deg {fmt_number(robot.middle_joint_max_deg)}°)")
    if bottom < robot.middle_joint_min_deg:
        rep.at(path, f"beta_deg - alpha_deg = {fmt_number(bottom)}° is beyond the middle "
               f"joint's range (middle_joint_min_deg {fmt_number(robot.middle_joint_min_deg)}°)")


def _safety_torques(safety: Safety, robot: RobotParams, rep: Reporter) -> None:
    """The mission's own torque limits must not exceed the robot's (Table I).

    Split from ``check_limits`` for its complexity.
    """
    if safety.max_joint_torque_nm > robot.max_continuous_torque_nm:
        rep.at(("safety", "max_joint_torque_nm"),
               f"{fmt_number(safety.max_joint_torque_nm)} Nm is over the robot's continuous joint "
               f"torque of {fmt_number(robot.max_continuous_torque_nm)} Nm (Table I)")
    if safety.peak_joint_torque_nm > robot.peak_torque_nm:
        rep.at(("safety", "peak_joint_torque_nm"),
               f"{fmt_number(safety.peak_joint_torque_nm)} Nm is over the robot's peak joint "
               f"torque of {fmt_number(robot.peak_torque_nm)} Nm (Table I)")


@dataclass(frozen=True)
class _TorqueCheck:
    """A written torque against the mission's ``safety.max_joint_torque_nm`` (None: no safety part).

    A class, not a closure in ``check_limits``: the same check serves validated
    steps and ``_written_limits``, and a closure's branches would count into
    ``check_limits``'s complexity.
    """

    limit_nm: float | None
    rep: Reporter

    def __call__(self, path: PathT, value_nm: float | None) -> None:
        if value_nm is not None and self.limit_nm is not None and abs(value_nm) > self.limit_nm:
            self.rep.at(path, f"|{fmt_number(value_nm)}| Nm is over the joint torque limit of "
                        f"{fmt_number(self.limit_nm)} Nm (safety.max_joint_torque_nm)")


def check_limits(
    control: ControlDefaults | None,
    safety: Safety | None,
    steps: Sequence[BaseModel | None],
    written: Mapping[int, WrittenLimits],
    robot: RobotParams,
    rep: Reporter,
) -> None:
    """Every speed, torque and trajectory of the mission against ``robot``'s limits.

    ``control``, ``safety`` and ``steps`` are the parts that validated (None
    where the schema rejected them); ``written`` the numbers the steps the
    schema rejected still give (mission/parts.py).
    """
    max_speed = robot.max_speed_mps
    _speed(("control", "speed_mps"), control.speed_mps if control else None, max_speed, rep)
    if safety is not None:
        _safety_torques(safety, robot, rep)
    torque = _TorqueCheck(safety.max_joint_torque_nm if safety is not None else None, rep)
    if control is not None:
        torque(("control", "torque_nm"), control.torque_nm)
    for i, step in enumerate(steps):
        if step is None:
            # the schema rejected something else in this step: its speed, torque and
            # trajectory are still checked as written, so one run reports every error
            if i in written:
                _written_limits(written[i], ("steps", i, written[i].kind), max_speed, torque, robot, rep)
            continue
        if isinstance(step, PluginStep):
            continue
        kind = step_kind(step)
        params = step_params(step)
        base: PathT = ("steps", i, kind)
        _speed((*base, "speed_mps"), getattr(params, "speed_mps", None), max_speed, rep)
        if isinstance(params, StraightParams | BendParams | TBranchParams):
            torque((*base, "torque_nm"), params.torque_nm)
        if isinstance(params, TBranchParams):
            _speed((*base, "approach_speed_mps"), params.approach_speed_mps, max_speed, rep)
            _trajectory(params, base, robot, rep)
        elif isinstance(params, ReturnParams):
            pass


def _written_limits(
    step: WrittenLimits,
    base: PathT,
    max_speed: float,
    torque: Callable[[PathT, float | None], None],
    robot: RobotParams,
    rep: Reporter,
) -> None:
    """The robot limits of one schema-invalid step, on the values the file gives.

    Only values the schema itself accepts are judged here (a positive speed, α
    in (0, 90]°, β in [−90, 90]°), so no field gets two errors.
    """
    _speed((*base, "speed_mps"), step.speed_mps, max_speed, rep)
    if step.kind in ("straight", "bend", "tbranch"):
        torque((*base, "torque_nm"), step.torque_nm)
    if step.kind != "tbranch":
        return
    alpha, beta = step.alpha_deg, step.beta_deg
    if alpha is None or beta is None or not (0.0 < alpha <= 90.0 and -90.0 <= beta <= 90.0):
        return
    _joint_span((*base, "trajectory", "alpha_deg"), alpha, beta, robot, rep)


def _trajectory(params: TBranchParams, base: PathT, robot: RobotParams, rep: Reporter) -> None:
    """The trajectory's joint span (eq. 17) and peak joint speed must be within the robot's."""
    traj = params.trajectory
    path = (*base, "trajectory")
    _joint_span((*path, "alpha_deg"), traj.alpha_deg, traj.beta_deg, robot, rep)
    omegas = [traj.omega_rad_s]
    adapt = params.retry.adapt
    if adapt is not None and adapt.omega_rad_s:
        omegas += adapt.omega_rad_s
    # Peak joint speed of eq. (17): |dθ3/dt| = α·ω.
    peak = max(math.radians(traj.alpha_deg) * w for w in omegas)
    if peak > robot.joint_speed_rad_s:
        rep.at((*path, "omega_rad_s"), f"the trajectory's peak joint speed alpha·omega = "
               f"{peak:.2f} rad/s is over the joint's {fmt_number(robot.joint_speed_rad_s)} rad/s "
               "(joint_speed_rad_s, Table I)")
    if adapt is not None:
        apath = (*base, "retry", "adapt")
        for name in (*THRESHOLD_FIELDS, "omega_rad_s", "backoff_m"):
            values = getattr(adapt, name)
            if not values:
                continue
            if len(values) > params.retry.attempts:
                rep.at((*apath, name), f"{len(values)} values for {params.retry.attempts} attempts"
                       " (element k applies to attempt k+1; the extra ones are never used)")
            for j, v in enumerate(values):
                if v <= 0:
                    rep.at((*apath, name, j), f"must be greater than 0, got {fmt_number(v)}")
