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
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from airo_mission.control.trajectory import trajectory_duration_s

__all__ = ["TIMEOUT_FLOOR_S", "TIMEOUT_MARGIN", "TIMEOUT_MAX_S", "traverse_s", "needed_s", "default_timeout_s"]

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
