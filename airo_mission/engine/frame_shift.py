"""A resumed run's frame times: shifted by one constant so that time goes on from the run's last record.

The resumed backend's clock starts where it starts (a re-driven simulation at
the stop, a real robot at its own time); :class:`ShiftedBackend` moves every
frame by the :class:`FrameShift` fixed at its first frame, so telemetry and
event time never run back across a resume.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from airo_mission.backends.base import Backend, Command, SensorFrame

__all__ = ["FrameShift", "ShiftedBackend"]


class FrameShift:
    """A constant offset on ``t_s``, fixed at the first frame after the resume.

    The first frame lands one period after the last recorded row; every later
    frame keeps its time from the first, so telemetry time never runs back.
    """

    __slots__ = ("last_t_s", "period_s", "time_offset_s")

    def __init__(self, last_t_s: float, period_s: float, time_offset_s: float | None = None) -> None:
        self.last_t_s = last_t_s
        self.period_s = period_s
        #: fixed at the first frame (given: a re-drive applies a recorded segment's offset)
        self.time_offset_s: float | None = time_offset_s

    def apply(self, frame: SensorFrame) -> SensorFrame:
        if self.time_offset_s is None:
            self.time_offset_s = self.last_t_s + self.period_s - frame.t_s
        return replace(frame, t_s=frame.t_s + self.time_offset_s)


class ShiftedBackend(Backend):
    """The resumed run's backend with :class:`FrameShift` applied to every frame it reads.

    Everything else goes to the wrapped backend unchanged (attributes too),
    so the runner's tick knows nothing of resumes.
    """

    def __init__(self, inner: Backend, shift: FrameShift) -> None:
        self.inner = inner
        self.shift = shift
        self.period_s = inner.period_s
        self.simulated_time = inner.simulated_time
        self.noisy_sensors = inner.noisy_sensors

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def open(self) -> None:
        self.inner.open()

    def read(self) -> SensorFrame:
        return self.shift.apply(self.inner.read())

    def send(self, command: Command) -> None:
        self.inner.send(command)

    def safe_stop(self) -> None:
        self.inner.safe_stop()

    def close(self) -> None:
        self.inner.close()

    def ground_truth(self) -> dict[str, Any] | None:
        return self.inner.ground_truth()
