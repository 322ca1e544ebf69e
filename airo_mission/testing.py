"""Conformance checks for plugin authors: run them against your backend or detector.

Like Gymnasium's ``check_env``: a third party calls :func:`check_backend` or
:func:`check_detector` in its own test suite with a *factory* (a zero-arg
callable that returns a fresh instance) and gets an :class:`AssertionError`
with a message that says what was expected and what came, or a small report
dict when everything holds. The project runs the same checks against every
built-in backend and every detector registered in the
``airo_mission.detectors`` entry-point group (``tests/test_conformance.py``).

What :func:`check_backend` checks (in this order):

1. **Interface**: the instance is a :class:`~airo_mission.backends.base.Backend`,
   ``open/read/send/safe_stop/close`` are callable, ``period_s`` is a positive
   finite number, ``simulated_time`` is a bool.
2. **Lifecycle**: ``open()`` (twice: idempotent), then per tick ``read()`` →
   a well-formed :class:`SensorFrame` (finite time, int ``seq``, ``Mode`` and
   ``FaultFlag`` values, time and seq never going back) and ``send(Command)``.
   Backends on the wall clock (``simulated_time = False``) are paced at
   ``period_s`` by the checker.
3. **Mode echo** (inferred unless ``echoes_mode`` is given): commanding
   TORQUE then IDLE and seeing each echoed in ``frame.mode`` means the
   backend echoes modes.
4. **Safe stop**: ``safe_stop()`` twice never raises, and where the backend
   echoes modes the frames after it report ``BRAKE`` within ``brake_ticks``.
5. **Close**: ``close()`` twice never raises; ``safe_stop()`` after close never
   raises; ``read()`` after close raises the project's ``BackendError``.
6. **Context manager**: ``with factory() as b: b.read()`` works.
7. **Determinism by seed**: two fresh instances fed the same commands give
   identical frames (simulated time: frame for frame; wall clock: the
   frames both saw agree in value and order, and they saw mostly the same
   ones — a wall-clock host may miss or repeat a frame).

What :func:`check_detector` checks: it is a
:class:`~airo_mission.detection.base.Detector` with a pydantic ``Params``
model and a non-empty ``name``; ``update`` returns None or a well-formed
:class:`Detection` (finite values, ``detector`` equal to ``name``) and leaves a
float ``statistic``; two fresh instances fed the same samples give the same
detections and statistics; ``reset()`` restores the initial behaviour (the
same outputs as a fresh instance, the same initial statistic); a NaN sample
raises nothing but the project's own errors.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from pydantic import BaseModel

from airo_mission.backends.base import Backend, Command, FaultFlag, Mode, SensorFrame
from airo_mission.detection.base import Detection, Detector, DetectorSample
from airo_mission.errors import AiroMissionError, BackendError

__all__ = ["check_backend", "check_detector", "default_detector_samples"]

_REQUIRED_BACKEND_METHODS = ("open", "read", "send", "safe_stop", "close")
_FrameKey = tuple[float, float, float, float, float, int, int]


def _fail(what: str, expected: str, got: Any) -> AssertionError:
    return AssertionError(f"{what}: expected {expected}, got {got!r}")


def _check_frame(frame: Any, where: str) -> SensorFrame:
    if not isinstance(frame, SensorFrame):
        raise _fail(f"{where}: read()", "a SensorFrame", type(frame).__name__)
    if not (isinstance(frame.t_s, int | float) and math.isfinite(frame.t_s)):
        raise _fail(f"{where}: frame.t_s", "a finite number of seconds", frame.t_s)
    if not isinstance(frame.seq, int):
        raise _fail(f"{where}: frame.seq", "an int", frame.seq)
    if not isinstance(frame.mode, Mode):
        raise _fail(f"{where}: frame.mode", "a Mode", frame.mode)
    if not isinstance(frame.faults, FaultFlag):
        raise _fail(f"{where}: frame.faults", "a FaultFlag", frame.faults)
    for name in ("psi1_deg", "psi2_deg", "odometry_m", "wheel_speed_mps", "roll_deg"):
        if not isinstance(getattr(frame, name), int | float):
            raise _fail(f"{where}: frame.{name}", "a float", getattr(frame, name))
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
            raise _fail(f"{name}: determinism", f"{len(a)} frames from both instances", len(b))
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
    name = type(backend).__name__
    if not isinstance(backend, Backend):
        raise _fail("factory()", "an airo_mission.backends.base.Backend", type(backend).__name__)
    for method in _REQUIRED_BACKEND_METHODS:
        if not callable(getattr(backend, method, None)):
            raise _fail(f"{name}.{method}", "a method", getattr(backend, method, None))
    period = backend.period_s
    if not (isinstance(period, int | float) and math.isfinite(period) and period > 0):
        raise _fail(f"{name}.period_s", "a positive number of seconds", period)
    if not isinstance(backend.simulated_time, bool):
        raise _fail(f"{name}.simulated_time", "a bool", backend.simulated_time)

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
    try:
        backend.read()
    except BackendError:
        pass
    except Exception as exc:  # noqa: BLE001 - reported as a conformance failure
        raise _fail(f"{name}: read() after close()", "BackendError", f"{type(exc).__name__}: {exc}") from exc
    else:
        raise _fail(f"{name}: read() after close()", "BackendError", "a frame")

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


def default_detector_samples(n_flat: int = 60, n_step: int = 20, seed: int = 0) -> list[DetectorSample]:
    """An approach then a contact loss: ψ2 flat with 0.25° noise, then 5° higher (cf. eq. 18)."""
    rng = np.random.default_rng(seed)
    out = []
    for j in range(n_flat + n_step):
        psi2 = -46.0 + (5.0 if j >= n_flat else 0.0) + float(rng.normal(0.0, 0.25))
        psi1 = -34.5 + float(rng.normal(0.0, 0.25))
        out.append(DetectorSample(t_s=0.05 * (j + 1), psi1_deg=psi1, psi2_deg=psi2, tau3_nm=-1.0,
                                  odometry_m=0.0025 * (j + 1)))
    return out


def _outputs(det: Detector, samples: Sequence[DetectorSample], name: str) -> list[tuple[Any, ...]]:
    out: list[tuple[Any, ...]] = []
    for i, sample in enumerate(samples):
        result = det.update(sample)
        stat = det.statistic
        if not isinstance(stat, int | float):
            raise _fail(f"{name}: statistic after update {i}", "a float (NaN while not armed)", stat)
        if result is not None:
            if not isinstance(result, Detection):
                raise _fail(f"{name}: update {i}", "None or a Detection", type(result).__name__)
            for field in ("t_s", "distance_m", "delta_psi2_deg", "statistic"):
                value = getattr(result, field)
                if not (isinstance(value, int | float) and math.isfinite(value)):
                    raise _fail(f"{name}: Detection.{field} at update {i}", "a finite number", value)
            if result.detector != det.name:
                raise _fail(f"{name}: Detection.detector", f"the detector's name '{det.name}'", result.detector)
        out.append((i, result, "nan" if math.isnan(stat) else float(stat)))
    return out


def check_detector(
    factory: Callable[[], Detector],
    *,
    samples: Sequence[DetectorSample] | None = None,
) -> dict[str, Any]:
    """Check a detector plugin; AssertionError says what is wrong (see the module docstring).

    ``factory()`` returns a fresh detector with its parameters set;
    ``samples`` defaults to :func:`default_detector_samples`. Returns
    ``{"detections": n}`` for the samples given.
    """
    det = factory()
    if not isinstance(det, Detector):
        raise _fail("factory()", "an airo_mission.detection.base.Detector", type(det).__name__)
    name = type(det).__name__
    params_model = getattr(type(det), "Params", None)
    if not (isinstance(params_model, type) and issubclass(params_model, BaseModel)):
        raise _fail(f"{name}.Params", "a pydantic model class", params_model)
    if not (isinstance(det.name, str) and det.name):
        raise _fail(f"{name}.name", "a non-empty registry name", det.name)
    for method in ("reset", "update"):
        if not callable(getattr(det, method, None)):
            raise _fail(f"{name}.{method}", "a method", getattr(det, method, None))
    initial_stat = det.statistic
    samples = list(samples) if samples is not None else default_detector_samples()

    det.reset()
    fresh = _outputs(det, samples, name)
    other = _outputs(factory(), samples, name)
    if fresh != other:
        first = next(i for i, (a, b) in enumerate(zip(fresh, other, strict=True)) if a != b)
        raise AssertionError(
            f"{name}: not deterministic: two fresh detectors fed the same samples differ at sample "
            f"{first}: {fresh[first]} != {other[first]}"
        )
    det.reset()
    stat = det.statistic
    if not ((math.isnan(stat) and math.isnan(initial_stat)) or stat == initial_stat):
        raise _fail(f"{name}: statistic after reset()", f"the initial value {initial_stat}", stat)
    again = _outputs(det, samples, name)
    if again != fresh:
        first = next(i for i, (a, b) in enumerate(zip(fresh, again, strict=True)) if a != b)
        raise AssertionError(
            f"{name}: reset() does not restore the initial behaviour: after reset, sample {first} "
            f"gives {again[first]}, a fresh detector {fresh[first]}"
        )
    nan_sample = DetectorSample(t_s=99.0, psi1_deg=math.nan, psi2_deg=math.nan, tau3_nm=math.nan,
                                odometry_m=math.nan)
    try:
        factory().update(nan_sample)
    except AiroMissionError:
        pass
    except Exception as exc:  # noqa: BLE001 - reported as a conformance failure
        raise _fail(f"{name}: update(NaN sample)", "None, a Detection or a project error",
                    f"{type(exc).__name__}: {exc}") from exc
    return {"detections": sum(1 for _, r, _ in fresh if r is not None)}
