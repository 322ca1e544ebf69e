"""The paper's eq. (18) detector on synthetic ψ2 sequences."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from airo_mission.detection.base import DetectorSample
from airo_mission.detection.moving_average import MovingAverageDetector, MovingAverageParams
from airo_mission.registry import DETECTORS, Registry


def _sample(j: int, psi2: float) -> DetectorSample:
    return DetectorSample(t_s=0.05 * j, psi1_deg=-34.5, psi2_deg=psi2, tau3_nm=-1.0, odometry_m=0.001 * j)


def _feed(det: MovingAverageDetector, values: list[float]) -> list[int]:
    return [j for j, v in enumerate(values) if det.update(_sample(j, v)) is not None]


def test_eq18_exact_value_at_the_first_armed_sample() -> None:
    det = MovingAverageDetector(MovingAverageParams())
    hits = []
    for j, v in enumerate([0.0] * 9 + [10.0]):
        d = det.update(_sample(j, v))
        if d is not None:
            hits.append(d)
    assert len(hits) == 1
    # j = 10: mean = 10/10 = 1, Δψ2 = 10 - 1 = 9
    assert hits[0].delta_psi2_deg == pytest.approx(9.0)
    assert hits[0].statistic == pytest.approx(9.0)
    assert hits[0].distance_m == pytest.approx(0.009)
    assert hits[0].detector == "moving_average"


def test_not_armed_before_min_samples() -> None:
    det = MovingAverageDetector(MovingAverageParams(min_samples=10))
    values = [-46.0] * 4 + [-30.0] * 4  # a huge step at the 5th sample
    assert _feed(det, values) == []
    assert math.isnan(det.statistic)
    assert det.samples == 8


def test_mean_runs_over_every_sample_since_reset() -> None:
    det = MovingAverageDetector(MovingAverageParams(threshold_deg=1.0))
    values = [-46.0] * 40 + [-44.8] * 40
    hits = _feed(det, values)
    assert hits and hits[0] == 40
    # Δψ2 decays as the mean catches up: j=80 → -44.8 - (-45.4) = 0.6, below the threshold
    assert det.statistic == pytest.approx(0.6)


def test_threshold_is_strict_and_one_sided() -> None:
    det = MovingAverageDetector(MovingAverageParams(threshold_deg=1.0, min_samples=2))
    # second sample: mean = 1.0, Δ = 1.0 exactly -> no trigger; a drop never triggers
    assert _feed(det, [0.0, 2.0]) == []
    det.reset()
    assert _feed(det, [0.0] * 10 + [-20.0]) == []


def test_reset_forgets_the_history() -> None:
    det = MovingAverageDetector(MovingAverageParams())
    _feed(det, [-46.0] * 30)
    det.reset()
    assert det.samples == 0 and math.isnan(det.statistic)
    # after a reset the old level is not remembered: a new constant level gives Δ = 0
    assert _feed(det, [-40.0] * 20) == []
    assert det.statistic == pytest.approx(0.0)


def test_noise_alone_rarely_triggers_at_one_degree() -> None:
    rng = np.random.default_rng(1234)
    false_runs = 0
    for _ in range(200):
        det = MovingAverageDetector(MovingAverageParams(threshold_deg=1.0))
        values = list(-46.03 + rng.normal(0.0, 0.25, 100))
        false_runs += bool(_feed(det, values))
    assert false_runs <= 4  # PHYSICS.md: ~0.2% per 100-sample run at σ = 0.25°


def test_a_1p5_degree_step_is_detected_quickly() -> None:
    rng = np.random.default_rng(99)
    delays = []
    for _ in range(50):
        det = MovingAverageDetector(MovingAverageParams(threshold_deg=1.0))
        values = list(-46.03 + rng.normal(0.0, 0.25, 140))
        values[100:] = [v + 1.5 for v in values[100:]]
        hits = [h for h in _feed(det, values) if h >= 100]
        assert hits, "a 1.5 deg step must be detected"
        delays.append(hits[0] - 100)
    assert float(np.median(delays)) <= 4  # ≤ 0.2 s at 50 ms


def test_params_are_validated() -> None:
    with pytest.raises(ValidationError):
        MovingAverageParams(threshold_deg=0.0)
    with pytest.raises(ValidationError):
        MovingAverageParams(min_samples=0)
    with pytest.raises(ValidationError):
        MovingAverageParams.model_validate({"threshold_deg": 1.0, "window": 3})


def test_found_through_the_detector_registry() -> None:
    cls = Registry(DETECTORS, "detector").get("moving_average")
    assert cls is MovingAverageDetector
    assert cls.Params is MovingAverageParams


def test_the_engines_detector_sample_is_the_constructors_frozen_sample() -> None:
    """detector_sample (the approach tick's fast path) builds what DetectorSample(...) builds, as frozen."""
    import dataclasses

    from airo_mission.detection.base import DetectorSample, detector_sample

    fast, slow = detector_sample(1.5, -2.0, 3.25, 0.5, 0.125), DetectorSample(1.5, -2.0, 3.25, 0.5, 0.125)
    assert type(fast) is DetectorSample
    assert fast == slow and hash(fast) == hash(slow) and dataclasses.asdict(fast) == dataclasses.asdict(slow)
    with pytest.raises(dataclasses.FrozenInstanceError):
        fast.psi2_deg = 0.0  # type: ignore[misc]
