"""``check_backend``: the conformance check of a backend (see :mod:`airo_mission.testing`)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

from airo_mission.backends.base import Backend, Command, FaultFlag, Mode, SensorFrame
from airo_mission.errors import BackendError

__all__ = ["check_backend", "fail"]

_REQUIRED_BACKEND_METHODS = ("open", "read", "send", "safe_stop", "close")
_FrameKey = tuple[float, float, float, float, float, int, int]


def fail(what: str, expected: str, got: Any) -> AssertionError:
    return AssertionError(f"{what}: expected {expected}, got {got!r}")


def _check_frame(frame: Any, where: str) -> SensorFrame:
    if not isinstance(frame, SensorFrame):
        raise fail(f"{where}: read()", "a SensorFrame", type(frame).__name__)
    if not (isinstance(frame.t_s, int | float) and math.isfinite(frame.t_s)):
        raise fail(f"{where}: frame.t_s", "a finite number of seconds", frame.t_s)
    if not isinstance(frame.seq, int):
        raise fail(f"{where}: frame.seq", "an int", frame.seq)
    if not isinstance(frame.mode, Mode):
        raise fail(f"{where}: frame.mode", "a Mode", frame.mode)
    if not isinstance(frame.faults, FaultFlag):
        raise fail(f"{where}: frame.faults", "a FaultFlag", frame.faults)
    for name in ("psi1_deg", "psi2_deg", "odometry_m", "wheel_speed_mps", "roll_deg"):
        if not isinstance(getattr(frame, name), int | float):
            raise fail(f"{where}: frame.{name}", "a float", getattr(frame, name))
    return frame


def _key(frame: SensorFrame) -> _FrameKey:
    """The values of a frame without its time base (NaN-safe: NaN becomes a marker)."""

    def v(x: float) -> float:
        return -1.2345e300 if math.isnan(x) else float(x)

    return (v(frame.psi1_deg), v(frame.psi2_deg), v(frame.odometry_m), v(frame.wheel_speed_mps),
            v(frame.roll_deg), int(frame.mode), int(frame.faults))


class _Driver:
    """Ticks one backend the way the runner does: read, then send; paced on the wall clock if needed."""

    def __init__(self, backend: Backend, name: str) -> None:
        self.b = backend
        self.name = name
        self.wall = not bool(backend.simulated_time)
        self.period_s = float(backend.period_s)
        self.frames: list[SensorFrame] = []
        self._next = time.monotonic()

    def tick(self, command: Command | None) -> SensorFrame:
        if self.wall:
            self._next += self.period_s
            delay = self._next - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        frame = _check_frame(self.b.read(), f"{self.name} tick {len(self.frames)}")
        if self.frames:
            prev = self.frames[-1]
            if frame.t_s < prev.t_s or frame.seq < prev.seq:
                raise AssertionError(
                    f"{self.name}: time went back: frame (t {frame.t_s}, seq {frame.seq}) after "
                    f"(t {prev.t_s}, seq {prev.seq})"
                )
        self.frames.append(frame)
        if command is not None:
            self.b.send(command)
        return frame


def _drive_script(ticks: int) -> list[Command]:
    """TORQUE with the wheels driving for ``ticks``, then IDLE with them stopped for 5."""
    drive = Command(Mode.TORQUE, torque_nm=-1.0, wheel_speed_mps=0.05)
    idle = Command(Mode.IDLE)
    return [drive] * ticks + [idle] * 5


def _run_script(backend: Backend, name: str, script: Sequence[Command]) -> _Driver:
    d = _Driver(backend, name)
    for command in script:
        d.tick(command)
    return d


def _echoes(frames: Sequence[SensorFrame], script: Sequence[Command]) -> bool:
    torque_end = sum(1 for c in script if c.mode is Mode.TORQUE)
    saw_torque = any(f.mode is Mode.TORQUE for f in frames[1 : torque_end + 1])
    saw_idle_after = any(f.mode is Mode.IDLE for f in frames[torque_end + 1 :])
    return saw_torque and saw_idle_after


def _same_stream(a: Sequence[SensorFrame], b: Sequence[SensorFrame], wall: bool, name: str) -> None:
    if not wall:
        for i, (fa, fb) in enumerate(zip(a, b, strict=False)):
            if (fa.t_s, fa.seq, _key(fa)) != (fb.t_s, fb.seq, _key(fb)):
                raise AssertionError(
                    f"{name}: not deterministic: two fresh instances fed the same commands differ at "
                    f"tick {i}: {fa} != {fb}"
                )
        if len(a) != len(b):
            raise fail(f"{name}: determinism", f"{len(a)} frames from both instances", len(b))
        return

    def dedup(frames: Sequence[SensorFrame]) -> list[_FrameKey]:
        out: list[_FrameKey] = []
        for f in frames:
            k = _key(f)
            if not out or out[-1] != k:
                out.append(k)
        return out

    ka, kb = dedup(a), dedup(b)
    index = {k: i for i, k in enumerate(ka)}
    common = [index[k] for k in kb if k in index]
    need = max(3, len(min(ka, kb, key=len)) // 2)
    if len(common) < need:
        raise AssertionError(
            f"{name}: not deterministic: two fresh instances fed the same commands share only "
            f"{len(common)} of {len(ka)}/{len(kb)} distinct frames (expected at least {need})"
        )
    if common != sorted(common):
        raise AssertionError(f"{name}: not deterministic: the frames both instances saw come in another order")


def _check_interface(backend: Any) -> str:
    """Reject a factory result the runner could not drive, before opening it.

    Split out of :func:`check_backend` so each check reads on its own; returns the class
    name the other messages start with.
    """
    name = type(backend).__name__
    if not isinstance(backend, Backend):
        raise fail("factory()", "an airo_mission.backends.base.Backend", type(backend).__name__)
    for method in _REQUIRED_BACKEND_METHODS:
        if not callable(getattr(backend, method, None)):
            raise fail(f"{name}.{method}", "a method", getattr(backend, method, None))
    period_s = backend.period_s
    if not (isinstance(period_s, int | float) and math.isfinite(period_s) and period_s > 0):
        raise fail(f"{name}.period_s", "a positive number of seconds", period_s)
    if not isinstance(backend.simulated_time, bool):
        raise fail(f"{name}.simulated_time", "a bool", backend.simulated_time)
    return name


def _check_read_after_close(backend: Backend, name: str) -> None:
    """A closed backend must refuse read() with a BackendError (the runner's one-line error), not a frame or a crash."""
    try:
        backend.read()
    except BackendError:
        pass
    except Exception as exc:  # noqa: BLE001 - reported as a conformance failure
        raise fail(f"{name}: read() after close()", "BackendError", f"{type(exc).__name__}: {exc}") from exc
    else:
        raise fail(f"{name}: read() after close()", "BackendError", "a frame")


def check_backend(
    factory: Callable[[], Backend],
    *,
    ticks: int = 20,
    brake_ticks: int = 2,
    echoes_mode: bool | None = None,
) -> dict[str, Any]:
    """Check a backend plugin; AssertionError says what is wrong (see the module docstring).

    ``factory()`` must return a fresh, unopened instance each call (its own
    seed, its own robot or emulator). ``ticks`` is the length of the driving
    script; ``brake_ticks`` how many frames after ``safe_stop()`` may pass
    before the mode echo says BRAKE; ``echoes_mode`` overrides the inference.
    Returns a report: ``{"echoes_mode", "frames", "simulated_time"}``.
    """
    backend = factory()
    name = _check_interface(backend)
    script = _drive_script(ticks)
    backend.open()
    try:
        backend.open()  # idempotent
        first = _run_script(backend, name, script)
        echo = _echoes(first.frames, script) if echoes_mode is None else echoes_mode
        backend.safe_stop()
        backend.safe_stop()  # idempotent
        after = [first.tick(None) for _ in range(brake_ticks)]
        if echo and not any(f.mode is Mode.BRAKE for f in after):
            raise AssertionError(
                f"{name}: safe_stop() did not leave the robot braked: modes echoed in the next "
                f"{brake_ticks} frames were {[f.mode.name for f in after]}, expected BRAKE"
            )
    finally:
        backend.close()
    backend.close()  # idempotent
    backend.safe_stop()  # after close: best effort, must not raise
    _check_read_after_close(backend, name)

    with factory() as ctx_backend:
        _check_frame(ctx_backend.read(), f"{name} (context manager)")

    second_backend = factory()
    second_backend.open()
    try:
        second = _run_script(second_backend, name, script)
    finally:
        second_backend.close()
    _same_stream(first.frames[: len(script)], second.frames, first.wall, name)
    return {"echoes_mode": echo, "frames": len(first.frames), "simulated_time": backend.simulated_time}


# ---------------------------------------------------------------- detectors


