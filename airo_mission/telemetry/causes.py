"""Where a pipe's features lie along the path, and the cause in words of a failed attempt.

Shared by the observations table and the report. The layout is the
simulator's (straights by length, bends by arc length, a tee by its opening,
the inner diameter), computed here from the pipe file alone, because the
report must not depend on a backend.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from airo_mission.mission.pipe import PipeBend, PipeNetwork, PipeTee

__all__ = ["FeatureSpan", "lay_out", "failure_cause", "CAUSES", "AT_JUNCTION", "DRIFT_FIXED_M", "DRIFT_FRACTION"]

#: How far odometry may be off the pipe file's chainage before a trigger counts as
#: early or late: a fixed part (wheel slip, the head's contact point) plus a share of
#: the distance driven (odometry drifts in bends). Measured on the example missions:
#: the inspection route's tee is triggered 1.3 cm before its file chainage of 1.04 m.
DRIFT_FIXED_M = 0.02
DRIFT_FRACTION = 0.02

#: The cause of a traverse that failed after a trigger at the junction.
AT_JUNCTION = "late trigger or traction loss"

#: Cause in words of each failure trigger of a step (``engine/steps/tbranch.py``
#: RETRYABLE and failures). ``None``: decided from where the trigger fired.
CAUSES: dict[str, str | None] = {
    "missed_junction": "missed junction",
    "approach_stalled": None,  # at the far wall without a trigger: missed; else traction
    "traverse_stalled": None,
    "tracking_error": None,
    "joint_overload": None,
    "attempt_timeout": None,
    "settle_stalled": "traction loss",
    "backoff_stalled": "traction loss",
    # the other steps' failures (straight, bend, return) and the mission's own
    "stalled": "traction loss",
    "roll_timeout": "roll not reached",
    "mission_timeout": "mission timeout",
    # the operator's (engine/operating.py)
    "operator_retry": "operator",
    "operator_abort": "operator",
}

@dataclass(frozen=True, slots=True)
class FeatureSpan:
    """A pipe segment laid out along the centre line, like the simulator lays it out."""

    index: int
    kind: str
    start_m: float
    length_m: float
    params: Any

    @property
    def end_m(self) -> float:
        return self.start_m + self.length_m


def lay_out(pipe: PipeNetwork) -> list[FeatureSpan]:
    """Chainage of each segment: straights by length, bends by arc, tees by the opening (the diameter)."""
    spans, s = [], 0.0
    for i, seg in pipe.features:
        if isinstance(seg, PipeBend):
            kind, length = "bend", math.radians(seg.angle_deg) * seg.radius_m
        elif isinstance(seg, PipeTee):
            kind, length = "tee", pipe.inner_diameter_m
        else:
            kind, length = "straight", seg.length_m
        spans.append(FeatureSpan(i, kind, s, length, seg))
        s += length
    return spans


def _tolerance_m(chainage_m: float) -> float:
    return DRIFT_FIXED_M + DRIFT_FRACTION * abs(chainage_m)


def failure_cause(
    trigger: str, detection_m: float | None, tee: FeatureSpan | None, diameter_m: float, fail_m: float
) -> str:
    """The cause in words of a failed attempt (see ``docs/report.md``, "Causes").

    ``detection_m`` is where the attempt's detector fired (None: it never did),
    ``tee`` the pipe file's tee for this step, ``fail_m`` where the failure fired.
    A traverse that failed after a trigger is judged by where the trigger fired
    against the tee's edge: before it (beyond the odometry tolerance) a false
    trigger; more than a quarter of the diameter (the turn window) past it a
    late trigger; at the junction, :data:`AT_JUNCTION`: a trigger a few mm too
    late and wheels that slip in the turn block the joint alike, and the robot's
    sensors cannot tell them apart (measured, docs/report.md).
    """
    fixed = CAUSES.get(trigger, "")
    if fixed:
        return fixed
    if fixed == "":
        return trigger.replace("_", " ")  # a plugin step's own failure, in its own words
    if trigger == "approach_stalled":
        if tee is not None and detection_m is None and fail_m >= tee.start_m - _tolerance_m(tee.start_m):
            return "missed junction"
        return "traction loss"
    if detection_m is None or tee is None:
        return AT_JUNCTION if detection_m is not None else "traction loss"
    tol = _tolerance_m(tee.start_m)
    if detection_m < tee.start_m - tol:
        return "false trigger"
    if detection_m > tee.start_m + diameter_m / 4.0 + tol:
        return "late trigger"
    return AT_JUNCTION
