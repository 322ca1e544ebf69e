"""Attempts per pipe feature, and the mission's per-attempt adaptations.

The ``transitions`` Retry feature resets its counter whenever a state is
entered from another one, so a back-off → approach loop would never exhaust
it (LIBRARY-NOTES.md). The count lives here instead, in the step that owns
the feature: it survives every sub-state change and is reset only when the
step itself is entered.
"""

from __future__ import annotations

from collections.abc import Sequence

from airo_mission.mission.model import RetryPolicy

__all__ = ["AttemptBudget", "adapted"]


def adapted(values: Sequence[float] | None, attempt: int, default: float) -> float:
    """The value for ``attempt`` (1-based): element attempt−1, the last one repeating."""
    if not values:
        return default
    return float(values[min(attempt, len(values)) - 1])


class AttemptBudget:
    """``attempts`` in all, the first included; ``attempt`` is the current one (1-based)."""

    def __init__(self, policy: RetryPolicy) -> None:
        self.policy = policy
        self.limit = policy.attempts
        self.attempt = 0

    def start_feature(self) -> None:
        """The step is entered: the first attempt begins."""
        self.attempt = 1

    def next_attempt(self) -> int:
        self.attempt += 1
        return self.attempt

    @property
    def can_retry(self) -> bool:
        return self.attempt < self.limit

    def threshold(self, name: str, default: float) -> float:
        """This attempt's detector threshold ``name`` (``threshold_deg`` or ``threshold_sigma``)."""
        a = self.policy.adapt
        return adapted(getattr(a, name) if a else None, self.attempt, default)

    def omega_rad_s(self, default: float) -> float:
        a = self.policy.adapt
        return adapted(a.omega_rad_s if a else None, self.attempt, default)

    def backoff_m(self) -> float:
        """Back-off after the current attempt failed (adapt.backoff_m[attempt−1])."""
        a = self.policy.adapt
        return adapted(a.backoff_m if a else None, self.attempt, self.policy.backoff_m)
