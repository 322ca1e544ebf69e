"""Conformance checks for plugin authors: run them against your backend, detector or step kind.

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

from airo_mission.testing.backends import check_backend
from airo_mission.testing.detectors import check_detector, default_detector_samples
from airo_mission.testing.steps import check_step

__all__ = ["check_backend", "check_detector", "check_step", "default_detector_samples"]
