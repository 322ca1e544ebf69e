"""The CUSUM detector: strict parameters, online noise estimates, steps, spikes, drift, the registry."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from airo_mission.detection.base import DetectorSample
from airo_mission.detection.cusum import CusumDetector, CusumParams
from airo_mission.detection.robust import ChannelNoise, student_threshold
from airo_mission.errors import MissionFileError
from airo_mission.mission.loader import load_mission_text
from airo_mission.registry import DETECTORS, Registry
from airo_mission.testing import check_detector

BASE_DEG = -46.0


def _samples(psi2: np.ndarray) -> list[DetectorSample]:
    return [DetectorSample(0.05 * j, -34.5, float(v), -1.0, 0.0025 * j) for j, v in enumerate(psi2)]


def _first(det: CusumDetector, psi2: np.ndarray) -> int | None:
    det.reset()
    for j, s in enumerate(_samples(psi2)):
        if det.update(s) is not None:
            return j
    return None


def _noise(n: int, seed: int, sigma: float = 0.25) -> np.ndarray:
    return BASE_DEG + sigma * np.random.default_rng(seed).standard_normal(n)


def test_params_are_strict_and_bounded() -> None:
    with pytest.raises(ValidationError):
        CusumParams(threshold_deg=1.0)  # type: ignore[call-arg]  # that is moving_average's
    with pytest.raises(ValidationError):
        CusumParams(threshold_sigma=0)
    with pytest.raises(ValidationError):
        CusumParams(min_samples=2)
    assert CusumParams().threshold_sigma == 3.0


def test_conformance_kit() -> None:
    check_detector(lambda: CusumDetector(CusumParams()))


def _estimate(x: np.ndarray) -> ChannelNoise:
    noise = ChannelNoise(window_samples=100)
    for v in x:
        noise.push(float(v))
    return noise


def test_noise_estimates_are_close_and_robust_to_spikes() -> None:
    rng = np.random.default_rng(5)
    for sigma in (0.1, 0.25, 0.5):
        x = BASE_DEG + sigma * rng.standard_normal(120)
        clean = _estimate(x)
        assert clean.sigma == pytest.approx(sigma, rel=0.2)
        assert clean.rho < 0.2
        x[::25] += 3.0  # a 3° spike every 25th sample (0.8 Hz), the first sample included
        spiky = _estimate(x)
        assert spiky.sigma < 1.3 * clean.sigma
        assert float(np.std(x)) > 1.5 * sigma  # a plain standard deviation is fooled


def test_correlated_noise_is_recognised() -> None:
    rng = np.random.default_rng(2)
    e = np.zeros(150)
    for k in range(1, 150):
        e[k] = 0.8 * e[k - 1] + math.sqrt(1 - 0.64) * 0.25 * rng.standard_normal()
    noise = ChannelNoise(window_samples=100)
    for v in BASE_DEG + e:
        noise.push(float(v))
    assert noise.rho > 0.5
    assert noise.dof < 30  # correlated samples count for less


def test_student_threshold_widens_for_few_samples() -> None:
    assert student_threshold(4.0, 1e9) == pytest.approx(4.0)
    assert student_threshold(4.0, 18) == pytest.approx(5.18, rel=0.02)  # exact t quantile 5.177
    assert student_threshold(4.0, 0) == math.inf


def test_triggers_on_a_step_and_not_before() -> None:
    hits = []
    for seed in range(10):
        x = _noise(140, seed)
        x[100:] += 1.5
        j = _first(CusumDetector(CusumParams()), x)
        assert j is not None and j >= 100, (seed, j)
        hits.append(j - 100)
    assert max(hits) <= 4  # within 0.2 s at 6 σ


def test_a_downward_step_never_triggers() -> None:
    x = _noise(200, 3)
    x[100:] -= 3.0
    assert _first(CusumDetector(CusumParams()), x) is None


def _triggers(det: object, psi2: np.ndarray) -> int:
    """Triggers over a long straight run, re-armed after each (as a benchmark window would)."""
    count = 0
    det.reset()  # type: ignore[attr-defined]
    for s in _samples(psi2):
        if det.update(s) is not None:  # type: ignore[attr-defined]
            count += 1
            det.reset()  # type: ignore[attr-defined]
    return count


def test_spikes_rarely_trigger_where_eq18_always_does() -> None:
    from airo_mission.detection.moving_average import MovingAverageDetector, MovingAverageParams

    x = _noise(4000, 11)
    x[60::40] += 3.0  # a 12 σ spike every 2 s: 99 spikes
    paper = _triggers(MovingAverageDetector(MovingAverageParams()), x)
    ours = _triggers(CusumDetector(CusumParams()), x)
    assert paper >= 90  # eq. (18) fires on (nearly) every spike
    assert ours <= paper // 5  # a clipped spike adds at most clip − drift = 2.5 σ to the sum


def test_nan_samples_carry_no_evidence() -> None:
    det = CusumDetector(CusumParams())
    x = _noise(60, 1)
    for s in _samples(x):
        det.update(s)
    before = det.statistic
    assert det.update(DetectorSample(3.05, math.nan, math.nan, math.nan, 0.2)) is None
    assert det.statistic == before


def test_threshold_sets_the_latency_monotonically() -> None:
    x = _noise(160, 7)
    x[100:] += 1.0
    firsts = [_first(CusumDetector(CusumParams(threshold_sigma=h)), x) for h in (2.0, 3.0, 5.0, 8.0)]
    assert all(f is not None for f in firsts)
    assert firsts == sorted(firsts)  # type: ignore[type-var]


def test_registered_and_configurable_from_a_mission() -> None:
    assert Registry(DETECTORS, "detector").get("cusum") is CusumDetector
    text = (Path(__file__).resolve().parent.parent / "missions" / "course-D.yaml").read_text()
    text = text.replace("{moving_average: {threshold_deg: 1.0, min_samples: 10}}", "{cusum: {threshold_sigma: 3.5}}")
    loaded = load_mission_text(text, "course-D-cusum.yaml")
    assert loaded.mission is not None
    bad = text.replace("{cusum:", "{cusm:")
    with pytest.raises(MissionFileError) as err:
        load_mission_text(bad, "bad.yaml")
    assert "did you mean 'cusum'" in str([e.message for e in err.value.errors])
    wrong = text.replace("threshold_sigma: 3.5", "threshold_sigmaa: 3.5")
    with pytest.raises(MissionFileError):
        load_mission_text(wrong, "wrong.yaml")
