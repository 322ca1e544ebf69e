"""Where a pipe's features lie along the path, and the cause in words of a failed attempt.

Shared by the observations table and the report. The layout is the
simulator's (straights by length, bends by arc length, a tee by its opening,
the inner diameter), computed here from the pipe file alone, because the
report must not depend on a backend.
"""

from __future__ import annotations

from airo_mission.mission.chainage import (
    DRIFT_FIXED_M,
    DRIFT_FRACTION,
    FeatureSpan,
    lay_out,
    odometry_tolerance_m,
)

__all__ = ["FeatureSpan", "lay_out", "failure_cause", "CAUSES", "AT_JUNCTION", "DRIFT_FIXED_M", "DRIFT_FRACTION"]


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
        if tee is not None and detection_m is None and fail_m >= tee.start_m - odometry_tolerance_m(tee.start_m):
            return "missed junction"
        return "traction loss"
    if detection_m is None or tee is None:
        return AT_JUNCTION if detection_m is not None else "traction loss"
    tol = odometry_tolerance_m(tee.start_m)
    if detection_m < tee.start_m - tol:
        return "false trigger"
    if detection_m > tee.start_m + diameter_m / 4.0 + tol:
        return "late trigger"
    return AT_JUNCTION
