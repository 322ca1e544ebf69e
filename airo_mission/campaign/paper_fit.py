"""The calibrated profile's one fitted parameter: roll misalignment, fitted to Table III (issue 28 item 2).

The derived profile (``airo-5.2``) predicts each course's per-attempt rate
p₀ with nothing fitted to Table III. The calibrated profile
(``airo-5.2-table3``) adds one mechanism with one parameter: on a route with
no wall in front and a non-vertical entry leg (B, C, D, E), the bending
plane's roll about the tee plane is off by δ ~ N(0, σ) per attempt, and an
attempt with |δ| > 20° (the bends' tolerance) misses the branch. The roll is
drawn independently of everything else, so those courses' rate is
p₀·(1 − q) with q = P(|δ| > 20°) = erfc(20°/(σ√2)), and the other courses
keep p₀. That makes the fit exact without re-simulating: maximise Table
III's negative-binomial log-likelihood over q, on all ten courses
(in-sample) or on nine with the tenth predicted (leave-one-course-out).

    python -m airo_mission.campaign.paper_fit docs/validation/centre.json

reads the derived profile's first attempts (``campaign/paper.py --json``)
and prints the fitted σ, q and both log-likelihoods as JSON.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from airo_mission.campaign.paper import (
    TABLE_III,
    nb_log_likelihood,
    smoothed_rate,
    table_iii_failures,
)

__all__ = [
    "ROLL_COURSES", "ROLL_TOLERANCE_DEG", "sigma_for_miss", "miss_for_sigma", "fit_miss", "fit_report",
    "fit_grid_report", "results_from", "main",
]

ROLL_COURSES = frozenset("BCDE")
"""No wall for the head to press on (C: the head swings into the opposite leg) and a non-vertical entry leg."""
ROLL_TOLERANCE_DEG = 20.0
"""The bends' roll tolerance (backends/sim/plant.py, BEND_ROLL_TOLERANCE_DEG)."""


def miss_for_sigma(sigma_deg: float, tolerance_deg: float = ROLL_TOLERANCE_DEG) -> float:
    """q = P(|N(0, σ)| > tolerance)."""
    return math.erfc(tolerance_deg / (sigma_deg * math.sqrt(2.0))) if sigma_deg > 0 else 0.0


def sigma_for_miss(q: float, tolerance_deg: float = ROLL_TOLERANCE_DEG) -> float:
    """The σ whose q is ``q`` (bisection on :func:`miss_for_sigma`, monotone in σ)."""
    if q <= 0.0:
        return 0.0
    lo, hi = 1e-3, 1e3
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if miss_for_sigma(mid, tolerance_deg) < q else (lo, mid)
    return math.sqrt(lo * hi)


def _log_likelihood(q: float, base: Mapping[str, float], courses: Iterable[str]) -> float:
    return sum(
        nb_log_likelihood(table_iii_failures(c), base[c] * (1.0 - q) if c in ROLL_COURSES else base[c])
        for c in courses
    )


def fit_miss(base: Mapping[str, float], courses: Iterable[str]) -> float:
    """The q in [0, 0.9] maximising Table III's log-likelihood on ``courses`` (golden-section, unimodal)."""
    chosen = list(courses)
    a, b = 0.0, 0.9
    g = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(100):
        c, d = b - g * (b - a), a + g * (b - a)
        if _log_likelihood(c, base, chosen) >= _log_likelihood(d, base, chosen):
            b = d
        else:
            a = c
    return (a + b) / 2.0


def fit_report(results: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """Fit and leave-one-course-out from the derived profile's ``{course: {"passed", "n"}}``."""
    base = {c: smoothed_rate(int(r["passed"]), int(r["n"])) for c, r in results.items()}
    missing = sorted(set(TABLE_III) - set(base))
    if missing:
        raise ValueError(f"no derived results for course(s) {', '.join(missing)}")
    q = fit_miss(base, TABLE_III)
    loo: dict[str, dict[str, float]] = {}
    for course in TABLE_III:
        q_c = fit_miss(base, [c for c in TABLE_III if c != course])
        loo[course] = {"q": q_c, "log_likelihood": _log_likelihood(q_c, base, [course])}
    return {
        "fitted": {"roll_misalignment_sigma_deg": sigma_for_miss(q), "miss_probability": q},
        "log_likelihood_in_sample": _log_likelihood(q, base, TABLE_III),
        "log_likelihood_leave_one_out": sum(v["log_likelihood"] for v in loo.values()),
        "leave_one_out": loo,
        "derived_log_likelihood": _log_likelihood(0.0, base, TABLE_III),
    }


def _best_on_grid(
    bases: Mapping[float, Mapping[str, float]], courses: list[str]
) -> tuple[float, float, float]:
    """(value, q, log L) maximising ``courses``' log-likelihood over the grid; a tie keeps the largest value."""
    best: tuple[float, float, float] | None = None
    for value in sorted(bases, reverse=True):
        q = fit_miss(bases[value], courses)
        ll = _log_likelihood(q, bases[value], courses)
        if best is None or ll > best[2] + 1e-9:
            best = (value, q, ll)
    assert best is not None
    return best


def fit_grid_report(name: str, results_by_value: Mapping[float, Mapping[str, Mapping[str, Any]]]) -> dict[str, Any]:
    """Two fitted parameters: ``name`` on a grid (a campaign per value) and the roll's q, exact at each value.

    Why a grid: unlike the roll, a parameter that acts inside the run (the
    rubber's unloading share moves the Δψ2 step) needs a campaign per value;
    q is fitted exactly on top of each (as :func:`fit_report`). Leave one
    course out refits both on the other nine; where the nine are exactly
    flat in the value (no other course informs it), the tie keeps the largest
    value of the grid, the one nearest the derived profile.
    """
    bases = {
        float(v): {c: smoothed_rate(int(r["passed"]), int(r["n"])) for c, r in res.items()}
        for v, res in results_by_value.items()
    }
    for v, base in bases.items():
        missing = sorted(set(TABLE_III) - set(base))
        if missing:
            raise ValueError(f"no results for course(s) {', '.join(missing)} at {name}={v:g}")
    value, q, ll = _best_on_grid(bases, list(TABLE_III))
    loo: dict[str, dict[str, float]] = {}
    for course in TABLE_III:
        v_c, q_c, _ = _best_on_grid(bases, [c for c in TABLE_III if c != course])
        loo[course] = {name: v_c, "q": q_c, "log_likelihood": _log_likelihood(q_c, bases[v_c], [course])}
    return {
        "fitted": {name: value, "roll_misalignment_sigma_deg": sigma_for_miss(q), "miss_probability": q},
        "log_likelihood_in_sample": ll,
        "log_likelihood_leave_one_out": sum(v["log_likelihood"] for v in loo.values()),
        "leave_one_out": loo,
        "grid": {f"{v:g}": {"log_likelihood_q0": _log_likelihood(0.0, b, TABLE_III),
                            "log_likelihood_fitted_q": _log_likelihood(fit_miss(b, TABLE_III), b, TABLE_III)}
                 for v, b in sorted(bases.items())},
    }


def results_from(doc: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """``campaign/paper.py --json`` rows (or bench_fidelity's centre) as ``{course: {"passed", "n"}}``."""
    if "rows" in doc:
        return {r["course"]: {"passed": r["modes"]["passed"], "n": r["sim_trials"]} for r in doc["rows"]}
    courses = doc["centre"]["courses"]
    return {c: {"passed": round(v["rate"] * v["n"]), "n": v["n"]} for c, v in courses.items()}


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m airo_mission.campaign.paper_fit DERIVED.json", file=sys.stderr)
        return 2
    try:
        report = fit_report(results_from(json.loads(Path(args[0]).read_text(encoding="utf-8"))))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        print(f"error: {args[0]}: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
