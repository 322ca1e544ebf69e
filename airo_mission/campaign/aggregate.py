"""From per-trial records to the numbers of one mission: rates, intervals, latencies.

Records are taken in trial order and every sum runs in that order, so the
same records give bit-identical numbers whichever executor produced them.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Any

from airo_mission.campaign.stats import median_p95, rate, wilson_interval
from airo_mission.campaign.trial import FAILURE_CAUSES, TrialRecord

__all__ = ["aggregate_mission", "rate_entry", "failure_breakdown"]


def _ci(successes: int, n: int) -> list[float] | None:
    return list(wilson_interval(successes, n)) if n else None


def rate_entry(successes: int, n: int) -> dict[str, Any]:
    """``{"rate", "ci", "successes", "n"}`` for one proportion."""
    return {"rate": rate(successes, n), "ci": _ci(successes, n), "successes": successes, "n": n}


def failure_breakdown(records: Sequence[TrialRecord]) -> tuple[dict[str, int], list[dict[str, Any]]]:
    """Failed trials by cause (every cause listed, zeros included) and each failed trial with its seed.

    ``dry-run --seed SEED`` of the same mission (with the campaign's
    ``--detector``) reproduces a listed trial exactly: a trial is that dry-run, in memory.
    """
    causes = Counter(r.failure_cause or "other" for r in records if not r.completed)
    failing = [
        {"trial": r.trial_index, "seed": r.seed, "result": r.result, "cause": r.failure_cause or "other",
         "reason": r.reason}
        for r in records
        if not r.completed
    ]
    return {c: causes[c] for c in FAILURE_CAUSES}, failing


def aggregate_mission(records: Sequence[TrialRecord]) -> dict[str, Any]:
    """The statistics of one mission over its trials (keys of the ``--json`` contract, and more).

    ``first_attempt_rate`` pools every T-branch step of every trial (a step
    passed on its first attempt, out of steps attempted); ``per_attempt_rate``
    is Table III's way of counting (passes out of all attempts, retries
    included). Counts (``false_triggers``, ``missed``, ``traverse_failures``)
    are totals over all trials.
    """
    records = sorted(records, key=lambda r: r.trial_index)
    outcomes = [o for r in records for o in r.tbranches]
    steps_n = len(outcomes)
    first_ok = sum(1 for o in outcomes if o.first_attempt)
    passed = sum(1 for o in outcomes if o.passed)
    attempts_total = sum(o.attempts for o in outcomes)
    trials_n = len(records)
    completed = sum(1 for r in records if r.completed)
    latencies = [x for r in records for x in r.latencies_s]
    histogram = Counter(o.attempts for o in outcomes)
    per_step: dict[int, list[Any]] = {}
    for o in outcomes:
        per_step.setdefault(o.step_index, []).append(o)
    results = Counter(r.result for r in records)
    failures, failing = failure_breakdown(records)
    return {
        "first_attempt_rate": rate(first_ok, steps_n),
        "first_attempt_ci": _ci(first_ok, steps_n),
        "mission_success_rate": rate(completed, trials_n),
        "mission_success_ci": _ci(completed, trials_n),
        "mean_attempts": attempts_total / steps_n if steps_n else None,
        "latency_s": median_p95(latencies),
        "false_triggers": sum(r.false_triggers for r in records),
        "missed": sum(r.missed for r in records),
        "traverse_failures": sum(r.traverse_failures for r in records),
        "per_attempt_rate": rate(passed, attempts_total),
        "per_attempt_ci": _ci(passed, attempts_total),
        "attempts_histogram": {str(k): histogram[k] for k in sorted(histogram)},
        "results": {k: results[k] for k in sorted(results)},
        "trials_finished": trials_n,
        "failures": failures,
        "failing_trials": failing,
        "tbranch_steps": [
            {
                "step_index": index,
                "first_attempt_rate": rate(sum(o.first_attempt for o in items), len(items)),
                "first_attempt_ci": _ci(sum(o.first_attempt for o in items), len(items)),
                "mean_attempts": sum(o.attempts for o in items) / len(items),
            }
            for index, items in sorted(per_step.items())
        ],
        "mean_sim_time_s": sum(r.sim_time_s for r in records) / trials_n if trials_n else None,
    }
