"""Validation against the paper's Table III, judged by likelihood.

Table III stops each course at its fifth success (5/11 on course D: six
failures first), so a course's count of failures f is negative-binomial:
P(f | p) = C(f + 4, f) · p⁵ · (1 − p)^f, p the per-attempt success rate.
A model of the robot predicts p per course; its log-likelihood on Table III
(the per-course log C(f + 4, f) included) is what this module scores, next
to the baselines a simulator must beat to be worth its physics
(issue 28, "Validation by likelihood"):

* one rate for every course, 50/61 (the pooled MLE): −15.9;
* two rates, a wall in front (A, F, G, J: the paper's own list) or not:
  −11.0 fitted to Table III itself, −13.6 leave-one-course-out (each
  course predicted by the rate of the other courses of its group; the
  issue states −14.0, which this computation does not reproduce, see
  docs/validation.md);
* saturated (each course its own 5/(5 + f)): −7.0, the ceiling.

Spearman's rank correlation is kept as a figure (a perfect simulator
reaches 0.9 against a replicate of a 5–11-trial experiment only ~9 % of
the time, so it is no longer a target). The simulator's runs come from
:mod:`.paper_runs`; run this module to regenerate ``docs/validation.md``'s
figures::

    python -m airo_mission.campaign.paper --trials 200 --seeds 0 1 2 [--jobs J] [--json out.json]
        [--robot airo-5.2-table3]

``--robot airo-5.2-table3`` runs the calibrated profile (one parameter fitted
to Table III, :mod:`.paper_fit`); ``airo-5.2-swept`` the swept turn model and
``airo-5.2-swept-table3`` its calibrated profile (two parameters,
``bench/fit_swept_table3.py``).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Mapping, Sequence
from typing import Any

from airo_mission.campaign.stats import wilson_interval
from airo_mission.errors import AiroMissionError
from airo_mission.output_files import json_text, write_text_atomic

__all__ = [
    "TABLE_III", "STOP_AT_SUCCESSES", "WALL_IN_FRONT_PAPER", "PAPER_CAUSES", "table_iii_rate",
    "table_iii_failures", "spearman", "nb_log_likelihood", "nb_probability", "log_likelihood",
    "predictive_p_values", "constant_rates", "two_rate_rates", "two_rate_leave_one_out", "saturated_rates",
    "baselines", "smoothed_rate", "compare_with_table_iii", "profile_values", "main",
]

#: Table III of the paper: (successes, attempts) per course.
TABLE_III: dict[str, tuple[int, int]] = {
    "A": (5, 5), "B": (5, 6), "C": (5, 6), "D": (5, 11), "E": (5, 6),
    "F": (5, 5), "G": (5, 5), "H": (5, 7), "I": (5, 5), "J": (5, 5),
}
STOP_AT_SUCCESSES = 5
"""Section IV-D: "the number of trials and success rates were examined until five successes were achieved"."""
WALL_IN_FRONT_PAPER = frozenset("AFGJ")
"""Section IV-D: "the remaining courses with a wall in front of the robot: (A), (G), (J), and (F)"."""

#: What the paper says caused the failures (section IV-D), beside the simulator's failure modes.
PAPER_CAUSES: dict[str, str] = {
    "A": "none (passed very smoothly)",
    "B": "failed once; main → branch: no wall in front, insufficient propulsive force",
    "C": "failed once; head swings into the opposite leg (large signal)",
    "D": "sub-threshold: Δψ2 did not exceed 1°, gravity presses link 3 on the wall",
    "E": "failed once; main → branch: no wall in front, insufficient propulsive force",
    "F": "none (passed very smoothly)",
    "G": "none (passed very smoothly)",
    "H": "sub-threshold, as D with a smaller gravity moment",
    "I": "none (passed very smoothly)",
    "J": "none (passed very smoothly)",
}


def table_iii_rate(course: str) -> float:
    successes, attempts = TABLE_III[course]
    return successes / attempts


def table_iii_failures(course: str) -> int:
    """Failures before the fifth success on ``course`` (6 on D)."""
    successes, attempts = TABLE_III[course]
    return attempts - successes


# ------------------------------------------------------------ negative-binomial likelihood


def nb_probability(failures: int, rate: float, successes: int = STOP_AT_SUCCESSES) -> float:
    """P(``failures`` before the ``successes``-th success) at per-attempt success ``rate``."""
    return math.exp(nb_log_likelihood(failures, rate, successes))


def nb_log_likelihood(failures: int, rate: float, successes: int = STOP_AT_SUCCESSES) -> float:
    """log C(f + r − 1, f) + r·log p + f·log(1 − p); −inf when the count is impossible at ``rate``."""
    if failures < 0 or not 0.0 <= rate <= 1.0:
        raise ValueError(f"need failures >= 0 and a rate in [0, 1], got {failures}, {rate}")
    if rate == 0.0:
        return -math.inf
    if rate == 1.0:
        return 0.0 if failures == 0 else -math.inf
    return math.log(math.comb(failures + successes - 1, failures)) + successes * math.log(rate) + failures * math.log1p(-rate)


def log_likelihood(rates: Mapping[str, float]) -> float:
    """Table III's log-likelihood under per-course success ``rates`` (the courses given)."""
    return sum(nb_log_likelihood(table_iii_failures(c), p) for c, p in rates.items())


def predictive_p_values(failures: int, rate: float, successes: int = STOP_AT_SUCCESSES) -> dict[str, float]:
    """How surprising Table III's count is under ``rate``: P(F ≥ f) (too many failures) and P(F ≤ f) (too few)."""
    below = sum(nb_probability(k, rate, successes) for k in range(failures))
    at = nb_probability(failures, rate, successes)
    return {"at_least": max(0.0, min(1.0, 1.0 - below)), "at_most": max(0.0, min(1.0, below + at))}


def _pooled(courses: Sequence[str]) -> float:
    successes = sum(TABLE_III[c][0] for c in courses)
    attempts = sum(TABLE_III[c][1] for c in courses)
    return successes / attempts


def constant_rates() -> dict[str, float]:
    """One rate for every course, the pooled MLE 50/61."""
    p = _pooled(list(TABLE_III))
    return {c: p for c in TABLE_III}


def two_rate_rates(wall: frozenset[str] = WALL_IN_FRONT_PAPER) -> dict[str, float]:
    """Two rates, pooled over the courses with a wall in front and over the rest (fitted to Table III)."""
    groups = {True: [c for c in TABLE_III if c in wall], False: [c for c in TABLE_III if c not in wall]}
    return {c: _pooled(groups[c in wall]) for c in TABLE_III}


def two_rate_leave_one_out(wall: frozenset[str] = WALL_IN_FRONT_PAPER) -> dict[str, float]:
    """Each course's rate pooled over the *other* courses of its group: the two-rate model as a predictor."""
    return {
        c: _pooled([d for d in TABLE_III if d != c and (d in wall) == (c in wall)])
        for c in TABLE_III
    }


def saturated_rates() -> dict[str, float]:
    return {c: table_iii_rate(c) for c in TABLE_III}


def baselines() -> dict[str, float]:
    """The reference log-likelihoods of Table III (pure computation, no simulation)."""
    return {
        "constant": log_likelihood(constant_rates()),
        "two_rate_in_sample": log_likelihood(two_rate_rates()),
        "two_rate_leave_one_out": log_likelihood(two_rate_leave_one_out()),
        "saturated": log_likelihood(saturated_rates()),
    }


def smoothed_rate(successes: int, n: int) -> float:
    """The simulator's rate for the likelihood: (k + ½)/(n + 1) (Jeffreys), never exactly 0 or 1.

    A course the simulator passed in all of its n trials is not certain: the
    plug-in k/n = 1 would make one failure in Table III impossible (−inf).
    """
    if n <= 0:
        raise ValueError("no trials")
    return (successes + 0.5) / (n + 1.0)


# ------------------------------------------------------------ ranks (a figure, no longer a target)


def _ranks(values: Sequence[float]) -> list[float]:
    """Ranks from 1, ties sharing their average rank."""
    order = sorted(range(len(values)), key=lambda i: values[i])
    ranks = [0.0] * len(values)
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and values[order[j + 1]] == values[order[i]]:
            j += 1
        for k in range(i, j + 1):
            ranks[order[k]] = (i + j) / 2 + 1
        i = j + 1
    return ranks


def spearman(x: Sequence[float], y: Sequence[float]) -> float | None:
    """Spearman's rank correlation (Pearson on average ranks); None if either side is constant."""
    if len(x) != len(y) or len(x) < 2:
        raise ValueError("spearman needs two sequences of the same length, at least 2")
    rx, ry = _ranks(x), _ranks(y)
    mx, my = sum(rx) / len(rx), sum(ry) / len(ry)
    sxy = sum((a - mx) * (b - my) for a, b in zip(rx, ry, strict=True))
    sxx = sum((a - mx) ** 2 for a in rx)
    syy = sum((b - my) ** 2 for b in ry)
    if sxx == 0 or syy == 0:
        return None
    return sxy / math.sqrt(sxx * syy)


# ------------------------------------------------------------ the comparison


def _row(course: str, result: Mapping[str, Any]) -> dict[str, Any]:
    k, n = TABLE_III[course]
    passed, trials = int(result["passed"]), int(result["n"])
    p = smoothed_rate(passed, trials)
    f = table_iii_failures(course)
    return {
        "course": course,
        "paper": f"{k}/{n}",
        "paper_rate": k / n,
        "paper_ci": list(wilson_interval(k, n)),
        "sim_first_attempt_rate": passed / trials if trials else None,
        "sim_first_attempt_ci": list(wilson_interval(passed, trials)),
        "sim_trials": trials,
        "sim_inside_paper_ci": wilson_interval(k, n)[0] <= passed / trials <= wilson_interval(k, n)[1],
        "log_likelihood": nb_log_likelihood(f, p),
        "p_values": predictive_p_values(f, p),
        "modes": dict(result.get("modes") or {}),
        "paper_cause": PAPER_CAUSES[course],
    }


def compare_with_table_iii(results: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """Per course and overall: the simulator's first-attempt results against Table III.

    ``results`` maps a course letter to ``{"passed", "n", "modes"}`` (first
    attempts passed out of trials, and the first attempts' outcomes by mode,
    :func:`.paper_runs.course_results`). The log-likelihood sums the courses
    given; the baselines are over all ten.
    """
    rows = [_row(c, results[c]) for c in TABLE_III if c in results]
    sim = [r["sim_first_attempt_rate"] or 0.0 for r in rows]
    rho = spearman([r["paper_rate"] for r in rows], sim) if len(rows) >= 2 else None
    return {
        "rows": rows,
        "log_likelihood": sum(r["log_likelihood"] for r in rows),
        "courses": len(rows),
        "baselines": baselines(),
        "inside_paper_ci": sum(1 for r in rows if r["sim_inside_paper_ci"]),
        "spearman": rho,
    }


def _markdown(cmp: Mapping[str, Any]) -> str:
    from airo_mission.campaign.paper_runs import FIRST_ATTEMPT_MODES

    def pct(x: float | None) -> str:
        return "–" if x is None else f"{100 * x:.1f}%"

    failure_modes = [m for m in FIRST_ATTEMPT_MODES if m != "passed"]
    lines = [
        "| course | Table III (95% CI) | sim first attempt (95% CI) | log L | P(F≥f) | P(F≤f) | "
        + " | ".join(failure_modes) + " | the paper's stated cause |",
        "|---|---|---|---|---|---|" + "---|" * len(failure_modes) + "---|",
    ]
    for r in cmp["rows"]:
        lo, hi = r["paper_ci"]
        slo, shi = r["sim_first_attempt_ci"]
        modes = " | ".join(str(r["modes"].get(m, 0)) for m in failure_modes)
        lines.append(
            f"| {r['course']} | {r['paper']} ({100 * lo:.0f}–{100 * hi:.0f}%) | "
            f"{pct(r['sim_first_attempt_rate'])} ({100 * slo:.1f}–{100 * shi:.1f}%) of {r['sim_trials']} | "
            f"{r['log_likelihood']:.2f} | {r['p_values']['at_least']:.3f} | {r['p_values']['at_most']:.3f} | "
            f"{modes} | {r['paper_cause']} |"
        )
    b = cmp["baselines"]
    lines.append("")
    lines.append(
        f"log-likelihood of Table III: simulator {cmp['log_likelihood']:.2f} ({cmp['courses']} courses); "
        f"constant rate {b['constant']:.2f}; two rates {b['two_rate_in_sample']:.2f} in-sample, "
        f"{b['two_rate_leave_one_out']:.2f} leave-one-course-out; saturated {b['saturated']:.2f}. "
        f"Inside the paper's interval: {cmp['inside_paper_ci']} of {cmp['courses']}."
    )
    return "\n".join(lines)


def profile_values(name: str) -> dict[str, float]:
    """The fields in which built-in profile ``name`` differs from the derived ``airo-5.2`` (its fitted ones)."""
    from airo_mission.robot.params import RobotParams, robot_profile

    profile, derived = robot_profile(name), RobotParams()
    return {
        k: float(getattr(profile, k)) for k in RobotParams.model_fields
        if k != "name" and getattr(profile, k) != getattr(derived, k)
    }


def main(argv: list[str] | None = None) -> int:
    from airo_mission.campaign.paper_runs import course_results, default_missions

    parser = argparse.ArgumentParser(description="The simulator's first attempts against Table III, by likelihood")
    parser.add_argument("files", nargs="*", help="course missions (default missions/course-[A-J].yaml)")
    parser.add_argument("--trials", type=int, default=200, help="trials a course and seed")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], help="campaign seeds (trials add up)")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--json", help="write the comparison here")
    parser.add_argument("--robot", default="airo-5.2",
                        help="built-in profile the courses run with (airo-5.2-table3, airo-5.2-swept-table3: "
                             "the calibrated ones; airo-5.2-swept: the swept turn model)")
    args = parser.parse_args(argv)
    if args.trials <= 0 or args.jobs <= 0:
        print("error: --trials and --jobs must be positive", file=sys.stderr)
        return 2
    try:
        values = profile_values(args.robot)
    except AiroMissionError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    files = args.files or default_missions()
    results = course_results(files, trials=args.trials, seeds=args.seeds, jobs=args.jobs, values=values)
    cmp = compare_with_table_iii(results)
    if args.json:
        write_text_atomic(args.json, json_text(cmp) + "\n")
    print(_markdown(cmp))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
