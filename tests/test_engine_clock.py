"""Clocks, stall detection and per-attempt adaptations (no backend needed)."""

from __future__ import annotations

import pytest

from airo_mission.engine.clock import SimClock, WallClock
from airo_mission.engine.retry import adapted, attempt_value
from airo_mission.engine.steps.base import ProgressWatch
from airo_mission.mission.model import RetryPolicy


def test_sim_clock_jumps_without_waiting() -> None:
    c = SimClock()
    c.sleep_until(0.05)
    c.sleep_until(0.01)  # never goes back
    assert c.now() == pytest.approx(0.05) and c.overruns == 0


class _FakeTime:
    """A controllable monotonic time source for the wall clock's schedule arithmetic."""

    def __init__(self) -> None:
        self.t = 100.0
        self.slept: list[float] = []

    def monotonic(self) -> float:
        return self.t

    def sleep(self, s: float) -> None:
        self.slept.append(s)
        self.t += s


def test_wall_clock_keeps_a_drift_free_schedule_and_counts_overruns() -> None:
    ft = _FakeTime()
    clock = WallClock(ft.monotonic, ft.sleep)
    start = clock.now()
    for k, work_s in enumerate([0.01, 0.02, 0.07, 0.01, 0.01], start=1):
        ft.t += work_s
        clock.sleep_until(start + k * 0.05)
    # tick 3 started at 0.10 and worked 0.07 s: it ended at 0.17, past its 0.15 deadline
    assert clock.overruns == 1
    # deadlines are start + k·period: after the overrun the schedule is kept, not shifted
    assert ft.t == pytest.approx(start + 0.25)


def test_progress_watch_detects_a_stall_after_one_second() -> None:
    w = ProgressWatch(min_m=0.005, window_s=1.0)
    w.reset(0.0, 0.0)
    t, odo = 0.0, 0.0
    for _ in range(20):  # 2.5 mm per 50 ms tick: never a stall
        t += 0.05
        odo += 0.0025
        assert not w.stalled(t, odo)
    for i in range(21):
        t += 0.05
        stalled = w.stalled(t, odo + 0.0001 * i)
    assert stalled


def test_progress_watch_in_reverse() -> None:
    w = ProgressWatch()
    w.reset(0.0, 1.0, direction=-1.0)
    assert not w.stalled(0.9, 0.99)
    # moving forward is not progress when reversing
    assert w.stalled(2.0, 1.2)


def test_adaptations_per_attempt() -> None:
    assert adapted([1.0, 0.9, 0.8], 1, 5.0) == 1.0
    assert adapted([1.0, 0.9, 0.8], 3, 5.0) == 0.8
    assert adapted([1.0, 0.9, 0.8], 7, 5.0) == 0.8  # the last one repeats
    assert adapted(None, 2, 5.0) == 5.0
    policy = RetryPolicy.model_validate({"attempts": 3, "backoff_m": 0.2, "adapt": {"backoff_m": [0.1, 0.3]}})
    assert attempt_value(policy, "backoff_m", 1, policy.backoff_m) == 0.1
    assert attempt_value(policy, "backoff_m", 3, policy.backoff_m) == 0.3
    # nothing adapted: the default, whatever the attempt
    assert attempt_value(policy, "omega_rad_s", 2, 1.6) == 1.6
    with pytest.raises(KeyError):
        attempt_value(policy, "speed_mps", 1, 0.05)


def test_signal_handlers_are_restored_after_the_run() -> None:
    import signal

    from airo_mission.engine.signals import StopRequest, stop_on_signals

    before = (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM))
    stop = StopRequest()
    with stop_on_signals(stop):
        assert signal.getsignal(signal.SIGTERM) is not before[1]
        signal.raise_signal(signal.SIGTERM)  # only sets the flag
    assert stop.requested and stop.exit_code == 143
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
