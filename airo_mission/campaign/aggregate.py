"""From per-trial records to the numbers of one mission: rates, intervals, latencies.

Records are taken in trial order and every sum runs in that order, so the
same records give bit-identical numbers whichever executor produced them.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from airo_mission.campaign.stats import median_p95, rate, wilson_interval
from airo_mission.campaign.trial import ATTEMPT_CAUSES, FAILURE_CAUSES, TBranchOutcome, TrialRecord

__all__ = ["aggregate_mission", "rate_entry", "failure_breakdown", "junction_rows", "branch_turns"]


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


def _cause_counts(causes: Sequence[str]) -> dict[str, int]:
    """Counts by cause, every cause listed (zeros included), in the tables' order."""
    counter = Counter(causes)
    return {c: counter[c] for c in ATTEMPT_CAUSES}


def _junction_row(index: int, items: Sequence[TBranchOutcome], meta: Mapping[str, Any]) -> dict[str, Any]:
    """One T-branch step over all trials: its rates and the cause of every failed attempt."""
    first_ok = sum(o.first_attempt for o in items)
    causes = [c for o in items for c in o.attempt_causes]
    first_causes = [o.attempt_causes[0] for o in items if not o.first_attempt and o.attempt_causes]
    return {
        "step_index": index,
        "exit": meta.get("exit"),
        "passed_straight": bool(meta.get("passed_straight", False)),
        "chainage_m": meta.get("chainage_m"),
        "name": meta.get("name"),
        "trials": len(items),
        "first_attempt_rate": rate(first_ok, len(items)),
        "first_attempt_ci": _ci(first_ok, len(items)),
        "mean_attempts": sum(o.attempts for o in items) / len(items),
        "failed_attempts": len(causes),
        "attempt_causes": _cause_counts(causes),
        "failed_first_attempts": len(items) - first_ok,
        "first_attempt_causes": _cause_counts(first_causes),
    }


def junction_rows(
    records: Sequence[TrialRecord], steps: Mapping[int, Mapping[str, Any]] | None = None
) -> list[dict[str, Any]]:
    """One row per T-branch step over all trials (``tbranch_steps``), in step order."""
    per_step: dict[int, list[TBranchOutcome]] = {}
    for r in sorted(records, key=lambda r: r.trial_index):
        for o in r.tbranches:
            per_step.setdefault(o.step_index, []).append(o)
    return [_junction_row(i, items, (steps or {}).get(i, {})) for i, items in sorted(per_step.items())]


def branch_turns(
    outcomes: Sequence[TBranchOutcome], steps: Mapping[int, Mapping[str, Any]] | None = None
) -> list[TBranchOutcome]:
    """The outcomes of branch turns: T-branch steps whose tee is not passed straight (the headline's)."""
    return [o for o in outcomes if not (steps or {}).get(o.step_index, {}).get("passed_straight")]


def _pooled(outcomes: Sequence[TBranchOutcome]) -> dict[str, Any]:
    first_ok = sum(1 for o in outcomes if o.first_attempt)
    return {"rate": rate(first_ok, len(outcomes)), "ci": _ci(first_ok, len(outcomes)), "n": len(outcomes)}


def _mean_or_none(values: Sequence[float]) -> float | None:
    """The mean, or None (JSON null, the tables' '—') when there is nothing to average.

    Sums in the given order, as every sum here does (same records, same bits).
    """
    return sum(values) / len(values) if values else None


def _sorted_counts(values: Iterable[str]) -> dict[str, int]:
    """Counts by value, in sorted order (the document's ``results``)."""
    counter = Counter(values)
    return {k: counter[k] for k in sorted(counter)}


def _event_totals(records: Sequence[TrialRecord]) -> dict[str, int]:
    """``false_triggers``, ``undetected_junctions`` and ``traverse_failures``: totals over all trials.

    Apart from :func:`aggregate_mission` to keep its complexity under the project's bound (issue 24);
    the keys are in the document's order.
    """
    return {
        "false_triggers": sum(r.false_triggers for r in records),
        "undetected_junctions": sum(r.undetected_junctions for r in records),
        "traverse_failures": sum(r.traverse_failures for r in records),
    }


def _attempt_entries(outcomes: Sequence[TBranchOutcome], turns: Sequence[TBranchOutcome]) -> dict[str, Any]:
    """Table III's per-attempt rate (every T-branch step, retries included), the branch turns' attempts
    histogram and the cause of every failed attempt.

    Apart from :func:`aggregate_mission` to keep its complexity under the project's bound (issue 24);
    the keys are in the document's order.
    """
    passed = sum(1 for o in outcomes if o.passed)
    attempts_total = sum(o.attempts for o in outcomes)
    histogram = Counter(o.attempts for o in turns)
    return {
        "per_attempt_rate": rate(passed, attempts_total),
        "per_attempt_ci": _ci(passed, attempts_total),
        "attempts_histogram": {str(k): histogram[k] for k in sorted(histogram)},
        "attempt_causes": _cause_counts([c for o in outcomes for c in o.attempt_causes]),
    }


def aggregate_mission(
    records: Sequence[TrialRecord], steps: Mapping[int, Mapping[str, Any]] | None = None
) -> dict[str, Any]:
    """The statistics of one mission over its trials (keys of the ``--json`` contract, and more).

    ``steps``: what the mission says of each T-branch step (``exit``,
    ``passed_straight``, ``chainage_m``, ``name``; campaign.tbranch_meta).
    The headline ``first_attempt_rate`` pools the branch turns (T-branch steps
    that bend) of every trial, a step passed on its first attempt out of
    steps attempted; tees passed straight along the main line are apart
    (``passed_straight``), as each step is in ``tbranch_steps``.
    ``per_attempt_rate`` is Table III's way of counting (passes out of all
    attempts, retries included). Counts (``false_triggers``,
    ``undetected_junctions``, ``traverse_failures``) are totals over all trials.
    """
    steps = steps or {}
    records = sorted(records, key=lambda r: r.trial_index)
    outcomes = [o for r in records for o in r.tbranches]
    turns = branch_turns(outcomes, steps)
    straight = [o for o in outcomes if steps.get(o.step_index, {}).get("passed_straight")]
    headline = _pooled(turns)
    trials_n = len(records)
    completed = sum(1 for r in records if r.completed)
    failures, failing = failure_breakdown(records)
    return {
        "first_attempt_rate": headline["rate"],
        "first_attempt_ci": headline["ci"],
        "branch_turns": headline["n"],
        "passed_straight": _pooled(straight),
        "mission_success_rate": rate(completed, trials_n),
        "mission_success_ci": _ci(completed, trials_n),
        "mean_attempts": _mean_or_none([o.attempts for o in turns]),
        "latency_s": median_p95([x for r in records for x in r.latencies_s]),
        **_event_totals(records),
        **_attempt_entries(outcomes, turns),
        "results": _sorted_counts(r.result for r in records),
        "trials_finished": trials_n,
        "failures": failures,
        "failing_trials": failing,
        "tbranch_steps": junction_rows(records, steps),
        "mean_sim_time_s": _mean_or_none([r.sim_time_s for r in records]),
    }
