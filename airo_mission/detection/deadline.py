"""When a T-branch detection is in time: the simulator's failure mechanism turned into a latency deadline.

What fails an attempt in the simulator is distance, not time
(docs/simulator.md, "Traverse model"): the outcome is decided at the end of
the first 50 ms tick in which the joint has started to bend (θ3 past its
straight-pipe angle), and the attempt is *late* when the head is then more
than the allowed travel past the opening's edge — half the opening,
Dp/2 = 52 mm (the head's centre before the exit leg's axis), with no wall in
front or with the head hanging in the opposite leg; up to the stall (Dp − Rr = 71.5 mm) with a wall in front. Counted from
the sample that triggers:

1. the step answers the trigger tick with the approach's torque command and
   sends angle control on the next tick: one tick of command delay (50 ms);
2. the joint then needs ``bend_lag_s`` before θ3 passes its straight angle
   (the PID of eqs 13-14 following eq. 17 from −α + β, against the joint's
   load), seen at a tick end, so a whole number of ticks: 0.25 s at ω = 1.6
   and 0.30 s at ω = 1.2 on the routes without a wall in front, measured on
   the firmware model by ``bench/bench_detection.py`` (``bend_lag_s``);
3. the head moves at the true speed v all the while.

So a trigger with latency L after the contact loss (the head at the edge) is
in time when (L + delay + lag)·v ≤ allowed travel, i.e.
L ≤ allowed / v − delay − lag: 1.04 − 0.05 − 0.25 = 0.74 s on D, 0.69 s on H
at 0.05 m/s; at half the speed 1.78 s and 1.73 s. The head's sphere only
leaves the edge Rr/v = 0.65 s after its centre reached it
(``backends/sim/edge_release.py``), so little of that is left for detecting.

The oracle of the benchmark spends its false-trigger budget the same way a
detector does: a detector is credited when it triggers on any of the n
samples up to the deadline, each tested at the per-sample level α, so the
oracle's single test over those samples gets the window's level
1 − (1 − α)^n ≈ nα, not α.
"""

from __future__ import annotations

__all__ = ["TICK_S", "deadline_s", "in_time", "window_level", "per_sample_level", "rate"]

TICK_S = 0.05
"""The engine's tick: the trigger's angle command goes out one tick after the triggering sample."""


def deadline_s(allowed_travel_m: float, speed_mps: float, bend_lag_s: float, command_delay_s: float = TICK_S) -> float:
    """The latest latency after contact loss that still passes (see the module docstring)."""
    if speed_mps <= 0:
        raise ValueError(f"speed must be positive, got {speed_mps}")
    return allowed_travel_m / speed_mps - command_delay_s - bend_lag_s


def in_time(latency_s: float, deadline: float) -> bool:
    """A trigger at or after contact loss and no later than ``deadline`` (1 µs of rounding allowed)."""
    return 0.0 <= latency_s <= deadline + 1e-6


def window_level(per_sample_alpha: float, samples: int) -> float:
    """P(any false trigger) over ``samples`` independent tests at ``per_sample_alpha``: 1 − (1 − α)^n."""
    if not 0.0 <= per_sample_alpha < 1.0:
        raise ValueError(f"a level is a probability in [0, 1), got {per_sample_alpha}")
    return 1.0 - (1.0 - per_sample_alpha) ** max(0, samples)


def per_sample_level(budget: float, samples: int) -> float:
    """The per-sample level whose :func:`window_level` over ``samples`` is ``budget`` (the inverse)."""
    if not 0.0 <= budget < 1.0:
        raise ValueError(f"a budget is a probability in [0, 1), got {budget}")
    return 1.0 - (1.0 - budget) ** (1.0 / max(1, samples))


def rate(count: int, total: int) -> float | None:
    """count / total rounded to 4 places; None when there is nothing to count."""
    return round(count / total, 4) if total > 0 else None
