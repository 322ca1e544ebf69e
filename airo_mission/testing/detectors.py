"""``check_detector``: the conformance check of a detector (see :mod:`airo_mission.testing`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from pydantic import BaseModel

from airo_mission.detection.base import Detection, Detector, DetectorSample
from airo_mission.errors import AiroMissionError
from airo_mission.testing.backends import fail as _fail

__all__ = ["check_detector", "default_detector_samples"]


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


def _check_interface(det: Detector) -> str:
    """Reject a factory result that is not a usable detector, before feeding it samples.

    Split out of :func:`check_detector` so each check reads on its own; returns the class
    name the other messages start with.
    """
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
    return name


def _first_difference(a_outputs: list[tuple[Any, ...]], b_outputs: list[tuple[Any, ...]]) -> int:
    """Index of the first sample where two output lists differ, for a failure message that points at it."""
    return next(i for i, (a, b) in enumerate(zip(a_outputs, b_outputs, strict=True)) if a != b)


def _check_reset(det: Detector, samples: Sequence[DetectorSample], name: str, initial_stat: float,
                 fresh: list[tuple[Any, ...]]) -> None:
    """reset() must give back the initial statistic and a fresh detector's outputs (the engine re-arms with it)."""
    det.reset()
    stat = det.statistic
    if not ((math.isnan(stat) and math.isnan(initial_stat)) or stat == initial_stat):
        raise _fail(f"{name}: statistic after reset()", f"the initial value {initial_stat}", stat)
    again = _outputs(det, samples, name)
    if again != fresh:
        first = _first_difference(fresh, again)
        raise AssertionError(
            f"{name}: reset() does not restore the initial behaviour: after reset, sample {first} "
            f"gives {again[first]}, a fresh detector {fresh[first]}"
        )


def _check_nan_sample(factory: Callable[[], Detector], name: str) -> None:
    """A NaN sample (a dropped sensor frame) may be refused with a project error, never with a crash."""
    nan_sample = DetectorSample(t_s=99.0, psi1_deg=math.nan, psi2_deg=math.nan, tau3_nm=math.nan,
                                odometry_m=math.nan)
    try:
        factory().update(nan_sample)
    except AiroMissionError:
        pass
    except Exception as exc:  # noqa: BLE001 - reported as a conformance failure
        raise _fail(f"{name}: update(NaN sample)", "None, a Detection or a project error",
                    f"{type(exc).__name__}: {exc}") from exc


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
    name = _check_interface(det)
    initial_stat = det.statistic
    samples = list(samples) if samples is not None else default_detector_samples()

    det.reset()  # the engine resets a detector when it arms it, before the first sample
    fresh = _outputs(det, samples, name)
    other_det = factory()
    other_det.reset()
    other = _outputs(other_det, samples, name)
    if fresh != other:
        first = _first_difference(fresh, other)
        raise AssertionError(
            f"{name}: not deterministic: two fresh detectors fed the same samples differ at sample "
            f"{first}: {fresh[first]} != {other[first]}"
        )
    _check_reset(det, samples, name, initial_stat, fresh)
    _check_nan_sample(factory, name)
    return {"detections": sum(1 for _, r, _ in fresh if r is not None)}
