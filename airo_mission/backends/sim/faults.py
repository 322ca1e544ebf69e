"""Injected sensor and link faults (``SimOptions.faults``), applied to frames, never to the physics.

* ``freeze`` — the sensor goes stale: frames repeat the last good values and
  the same ``seq`` while it lasts;
* ``out_of_range`` — ψ2 reads beyond its mechanical range (R2·(θ3max + 30°))
  and the SENSOR_RANGE flag is set;
* ``nan`` — ψ1 and ψ2 read NaN;
* ``torque_spike`` — ψ1 jumps so that τ3 (eqs 1-4) reads 1.2 × the peak
  torque, with the OVER_TORQUE flag;
* ``comm_loss`` — :meth:`read` raises :class:`BackendError` while it lasts
  and commands sent meanwhile are lost (the firmware's watchdog then brakes).
"""

from __future__ import annotations

from airo_mission.mission.model import FaultInjection

__all__ = ["FaultSchedule"]


class FaultSchedule:
    """Which injected faults are active at a simulated time."""

    def __init__(self, faults: list[FaultInjection]) -> None:
        self.faults = list(faults)

    def active(self, t_s: float) -> set[str]:
        return {f.kind for f in self.faults if f.at_s <= t_s < f.at_s + f.duration_s + 1e-12}
