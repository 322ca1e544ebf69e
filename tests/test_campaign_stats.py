"""Wilson intervals and percentiles against known values and an independent implementation."""

from __future__ import annotations

import pytest
from scipy.stats import binomtest

from airo_mission.campaign.stats import median_p95, rate, wilson_interval


@pytest.mark.parametrize(
    ("k", "n", "low", "high"),
    [
        (5, 10, 0.2366, 0.7634),  # textbook value
        (0, 10, 0.0, 0.2775),
        (10, 10, 0.7225, 1.0),
        (5, 11, 0.2127, 0.7199),  # Table III, course D (by hand: centre 0.4663 ± 0.2536)
        (5, 6, 0.4365, 0.9699),  # Table III, courses B/C/E
        (81, 263, 0.2553, 0.3662),  # Agresti & Coull's example
    ],
)
def test_wilson_known_values(k: int, n: int, low: float, high: float) -> None:
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(low, abs=5e-4)
    assert hi == pytest.approx(high, abs=5e-4)


@pytest.mark.parametrize(("k", "n"), [(0, 1), (1, 1), (3, 7), (45, 100), (199, 200), (1, 1000)])
def test_wilson_matches_scipy(k: int, n: int) -> None:
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(ci.low, abs=1e-9)
    assert hi == pytest.approx(ci.high, abs=1e-9)


def test_wilson_edges_and_bad_input() -> None:
    assert wilson_interval(0, 0) == (0.0, 1.0)
    assert wilson_interval(0, 5)[0] == 0.0 and wilson_interval(5, 5)[1] == 1.0
    lo, hi = wilson_interval(50, 100)
    assert lo < 0.5 < hi and hi - lo < wilson_interval(5, 10)[1] - wilson_interval(5, 10)[0]
    for k, n in [(-1, 5), (6, 5), (0, -1)]:
        with pytest.raises(ValueError):
            wilson_interval(k, n)


def test_rate_and_percentiles() -> None:
    assert rate(0, 0) is None and rate(3, 4) == 0.75
    assert median_p95([]) == {"median": None, "p95": None}
    out = median_p95([float(x) for x in range(1, 101)])
    assert out["median"] == pytest.approx(50.5)
    assert out["p95"] == pytest.approx(95.05)
