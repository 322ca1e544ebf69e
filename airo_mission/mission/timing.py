"""How long a T-branch attempt needs after its trigger, and the default ``timeout_s`` from it.

``timeout_s`` runs from the trigger (docs/engine.md): the traverse follows
eq. (17) for ``periods · 2π / ω`` seconds, then the settle phase needs
``settle_m`` of odometry at the step's speed. So an attempt that goes well
needs

    needed_s = periods · 2π / ω_min + settle_m / speed_mps

(ω_min: the slowest ω any attempt uses, ``retry.adapt.omega_rad_s``
included). The default is the paper's 10 s goal, or 1.5 × needed_s rounded
up to a whole second when that is longer (slow approaches), at most 3600 s.
At 0.05 m/s with the paper's trajectory the default stays 10 s; at 0.0125
m/s it is 18 s instead of a timeout that aborts every run.

The same for the whole route: ``mission_timeout_s`` defaults to 1.5 × the
route's planned time (:func:`route_planned_s`), at least the 1800 s it always
was, so a 100 m survey at 0.05 m/s (2000 s) gets 3000 s instead of being cut
at 90 m; a written value shorter than the planned time is a validation error.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from airo_mission.control.trajectory import trajectory_duration_s

__all__ = ["TIMEOUT_FLOOR_S", "TIMEOUT_MARGIN", "TIMEOUT_MAX_S", "traverse_s", "needed_s", "default_timeout_s",
           "step_planned_s", "route_planned_s", "default_mission_timeout_s", "MISSION_TIMEOUT_FLOOR_S"]

TIMEOUT_FLOOR_S = 10.0
"""The paper's goal: through a T-branch within 10 s."""
TIMEOUT_MARGIN = 1.5
"""Room for wheel slip, stall checks and speed ramps over the ideal time."""
TIMEOUT_MAX_S = 3600.0
"""The schema's upper bound on ``timeout_s``."""


def traverse_s(omega_rad_s: float, periods: float, adapt_omegas: Sequence[float] | None = None) -> float:
    """The longest traverse any attempt makes (the slowest positive ω)."""
    omegas = [w for w in (omega_rad_s, *(adapt_omegas or ())) if w > 0]
    return max(trajectory_duration_s(w, periods) for w in omegas) if omegas else 0.0


def needed_s(traverse_time_s: float, settle_m: float, speed_mps: float) -> float:
    """Seconds from the trigger to the end of a successful settle."""
    return traverse_time_s + settle_m / speed_mps


def default_timeout_s(traverse_time_s: float, settle_m: float, speed_mps: float) -> float:
    """``timeout_s`` when the mission gives none (see the module docstring)."""
    scaled = math.ceil(TIMEOUT_MARGIN * needed_s(traverse_time_s, settle_m, speed_mps))
    return float(min(TIMEOUT_MAX_S, max(TIMEOUT_FLOOR_S, scaled)))


# ---------------------------------------------------------------- the whole route

MISSION_TIMEOUT_FLOOR_S = 1800.0
"""The default ``mission_timeout_s`` of a short route (as before the route-aware default)."""
MISSION_TIMEOUT_MAX_S = 86_400.0
"""The schema's upper bound on ``mission_timeout_s``."""
BEND_ROLL_S = 180.0 / 20.0
"""The longest roll to a bend's plane: 180° at the bend step's 20 °/s (engine/steps/bend.py)."""
BEND_DRIVE_M = 0.3
"""What a bend step drives without a pipe map (engine/steps/bend.py); a mapped bend's arc may be longer."""


def step_planned_s(kind: str, params: object, speed_mps: float, driven_m: float) -> tuple[float, float]:
    """(seconds, metres driven forward) a step takes when it goes as planned: first attempts, no stall.

    ``speed_mps`` is the mission's ``control.speed_mps`` (a step's own speed
    wins); ``driven_m`` what the steps before drove, which ``return: {to:
    entry}`` drives back. A T-branch counts its search window, the traverse
    and the settle; an ``inspect`` its dwell; a plugin step nothing (its
    time is the plugin's to know).
    """
    speed = float(getattr(params, "speed_mps", None) or speed_mps)
    if kind == "straight":
        distance = float(getattr(params, "distance_m", 0.0))
        return distance / speed, distance
    if kind == "bend":
        return BEND_ROLL_S + BEND_DRIVE_M / speed, BEND_DRIVE_M
    if kind == "tbranch":
        trajectory = getattr(params, "trajectory", None)
        travel = traverse_s(trajectory.omega_rad_s, trajectory.periods) if trajectory is not None else 0.0
        search_m, settle_m = float(getattr(params, "search_m", 0.0)), float(getattr(params, "settle_m", 0.0))
        return search_m / speed + needed_s(travel, settle_m, speed), search_m + settle_m
    if kind == "inspect":
        return float(getattr(params, "dwell_s", 0.0)), 0.0
    if kind == "return":
        written = getattr(params, "distance_m", None)
        back = float(written) if written is not None else driven_m
        return back / speed, -back
    return 0.0, 0.0


def route_planned_s(steps: Sequence[tuple[str, object]], speed_mps: float) -> float:
    """Seconds the whole route takes as planned (each step by :func:`step_planned_s`), from (kind, params)."""
    total_s, driven_m = 0.0, 0.0
    for kind, params in steps:
        seconds, metres = step_planned_s(kind, params, speed_mps, max(driven_m, 0.0))
        total_s += seconds
        driven_m += metres
    return total_s


def default_mission_timeout_s(planned_s: float) -> float:
    """``mission_timeout_s`` when the mission gives none: 1.5 × the planned time, at least 1800 s.

    The margin is :data:`TIMEOUT_MARGIN`, the one a T-branch attempt gets:
    room for wheel slip, stall checks and retries that go well.
    """
    scaled = float(math.ceil(TIMEOUT_MARGIN * planned_s))
    return min(MISSION_TIMEOUT_MAX_S, max(MISSION_TIMEOUT_FLOOR_S, scaled))
