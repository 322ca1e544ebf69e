"""Per-attempt values of a T-branch step: one pure function of (name, default, attempt).

The ``transitions`` Retry feature resets its counter whenever a state is
entered from another one, so a back-off → approach loop would never exhaust
it (LIBRARY-NOTES.md). The attempt counter lives in the step that owns the
pipe feature (:attr:`StepBehaviour.attempt`); the values a mission adapts
per attempt (``retry.adapt``: detector thresholds, ω, back-off) come from
:func:`attempt_value`, which keeps no state.
"""

from __future__ import annotations

from collections.abc import Sequence

from airo_mission.mission.model import RetryPolicy

__all__ = ["adapted", "attempt_value", "ADAPTABLE"]

#: The names ``retry.adapt`` may list per attempt.
ADAPTABLE = ("threshold_deg", "threshold_sigma", "omega_rad_s", "backoff_m")


def adapted(values: Sequence[float] | None, attempt: int, default: float) -> float:
    """The value for ``attempt`` (1-based): element attempt−1, the last one repeating."""
    if not values:
        return default
    return float(values[min(attempt, len(values)) - 1])


def attempt_value(policy: RetryPolicy, name: str, attempt: int, default: float) -> float:
    """``name``'s value for ``attempt`` under ``policy`` (``default`` when the mission adapts nothing)."""
    if name not in ADAPTABLE:
        raise KeyError(f"'{name}' is not adapted per attempt; one of {', '.join(ADAPTABLE)}")
    adapt = policy.adapt
    return adapted(getattr(adapt, name, None) if adapt is not None else None, attempt, default)
