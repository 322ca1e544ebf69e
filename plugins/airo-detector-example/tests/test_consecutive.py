"""The plugin's own tests: registered through the entry point, rejects a spike, fires on a step."""

from __future__ import annotations

import math

import pytest
from airo_detector_example import ConsecutiveDetector, ConsecutiveParams
from pydantic import ValidationError

from airo_mission.detection.base import DetectorSample
from airo_mission.registry import DETECTORS, Registry
from airo_mission.testing import check_detector


def _feed(det: ConsecutiveDetector, values: list[float]) -> list[int]:
    det.reset()
    hits = []
    for i, v in enumerate(values):
        if det.update(DetectorSample(0.05 * i, -34.5, v, -1.0, 0.0025 * i)) is not None:
            hits.append(i)
    return hits


def test_registered_under_the_entry_point() -> None:
    assert Registry(DETECTORS, "detector").get("consecutive") is ConsecutiveDetector


def test_a_single_spike_does_not_trigger_but_a_step_does() -> None:
    det = ConsecutiveDetector(ConsecutiveParams(threshold_deg=0.8, consecutive_samples=2))
    base = [-46.0] * 30
    assert _feed(det, base + [-43.0] + base) == []  # one 3° spike
    assert _feed(det, base + [-44.5] * 5)[0] == 31  # the second sample of the step


def test_one_sample_is_the_paper_detector() -> None:
    det = ConsecutiveDetector(ConsecutiveParams(threshold_deg=0.8, consecutive_samples=1))
    assert _feed(det, [-46.0] * 30 + [-43.0]) == [30]


def test_params_are_strict() -> None:
    with pytest.raises(ValidationError):
        ConsecutiveParams(threshold_deg=1.0, consecutive=2)  # type: ignore[call-arg]
    with pytest.raises(ValidationError):
        ConsecutiveParams(consecutive_samples=0)


def test_conformance() -> None:
    check_detector(lambda: ConsecutiveDetector(ConsecutiveParams()))
    assert math.isnan(ConsecutiveDetector(ConsecutiveParams()).statistic)
