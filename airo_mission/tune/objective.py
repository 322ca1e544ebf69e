"""How a candidate is scored: a campaign on the shared seeds, and the lexicographic rule that ranks them.

Every candidate runs the same campaign (same ``--trials``, same campaign
seed, so trial *k* of every candidate has the same simulator seed: paired
seeds, common random numbers), and the difference between two candidates
comes from their settings, not from luck. The objective is the first-attempt
rate subject to mission success ≥ ``min_success``: a candidate that meets
the constraint beats one that does not; among those that do, the higher
first-attempt rate wins, then the shorter time per junction, then the
earlier candidate. Optuna is told the same thing as a constraint
(``0.99 − mission success ≤ 0``), which its TPE sampler uses to steer.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from airo_mission.campaign.aggregate import branch_turns, junction_rows
from airo_mission.campaign.campaign import run_campaign, tbranch_meta
from airo_mission.campaign.executors import Executor
from airo_mission.campaign.stats import Z_95, wilson_interval
from airo_mission.campaign.trial import TrialRecord
from airo_mission.engine.signals import StopRequest
from airo_mission.mission.loader import LoadedMission

__all__ = ["Score", "evaluate", "score_records", "rank_key", "DEFAULT_MIN_SUCCESS"]

#: Mission success (retries included) a tuned mission must keep: the issue's ≥ 0.99.
DEFAULT_MIN_SUCCESS = 0.99


@dataclass(frozen=True)
class Score:
    """What one candidate's campaign came to; counts, so intervals can be recomputed."""

    first_ok: int  # branch turns passed on their first attempt (tees passed straight apart)
    steps_n: int  # branch turns attempted
    completed: int  # trials whose mission completed
    trials_n: int
    junction_time_s: float | None  # mean duration of a branch turn, retries included
    junction_time_ci: tuple[float, float] | None  # normal-approximation 95% interval of that mean
    mean_attempts: float | None
    failures: dict[str, int] = field(default_factory=dict)
    seeds: tuple[int, ...] = ()  # the simulator seed of each trial, in trial order
    #: one row per T-branch step (the campaign's ``tbranch_steps``: rate, attempts, causes of failed attempts)
    junctions: tuple[dict[str, Any], ...] = ()

    @property
    def first_attempt_rate(self) -> float:
        return self.first_ok / self.steps_n if self.steps_n else 0.0

    @property
    def first_attempt_ci(self) -> tuple[float, float]:
        return wilson_interval(self.first_ok, self.steps_n)

    @property
    def mission_success_rate(self) -> float:
        return self.completed / self.trials_n if self.trials_n else 0.0

    @property
    def mission_success_ci(self) -> tuple[float, float]:
        return wilson_interval(self.completed, self.trials_n)

    def feasible(self, min_success: float) -> bool:
        """Mission success (its point estimate) at least ``min_success``."""
        return self.trials_n > 0 and self.mission_success_rate >= min_success - 1e-12

    def as_dict(self, min_success: float) -> dict[str, Any]:
        return {
            "first_attempt_rate": self.first_attempt_rate,
            "first_attempt_ci": list(self.first_attempt_ci),
            "first_attempt": [self.first_ok, self.steps_n],
            "mission_success_rate": self.mission_success_rate,
            "mission_success_ci": list(self.mission_success_ci),
            "mission_success": [self.completed, self.trials_n],
            "feasible": self.feasible(min_success),
            "junction_time_s": self.junction_time_s,
            "junction_time_ci": list(self.junction_time_ci) if self.junction_time_ci else None,
            "mean_attempts": self.mean_attempts,
            "failures": {k: v for k, v in self.failures.items() if v},
            "tbranch_steps": list(self.junctions),
        }


def _mean_ci(values: list[float]) -> tuple[float | None, tuple[float, float] | None]:
    """Mean and its normal-approximation 95% interval (n ≥ 2; a single value has no spread)."""
    if not values:
        return None, None
    n = len(values)
    mean = math.fsum(values) / n
    if n < 2:
        return mean, (mean, mean)
    var = math.fsum((v - mean) ** 2 for v in values) / (n - 1)
    half = Z_95 * math.sqrt(var / n)
    return mean, (mean - half, mean + half)


def score_records(records: list[TrialRecord], steps: Mapping[int, Mapping[str, Any]] | None = None) -> Score:
    """The :class:`Score` of one candidate's trial records (in trial order).

    ``steps`` (campaign.tbranch_meta) says which T-branch steps pass a tee
    straight: the first-attempt rate is the branch turns', as the campaign's headline.
    """
    records = sorted(records, key=lambda r: r.trial_index)
    outcomes = branch_turns([o for r in records for o in r.tbranches], steps)
    durations = [o.duration_s for o in outcomes]
    mean_s, ci = _mean_ci(durations)
    failures: dict[str, int] = {}
    for r in records:
        if not r.completed:
            cause = r.failure_cause or "other"
            failures[cause] = failures.get(cause, 0) + 1
    return Score(
        first_ok=sum(1 for o in outcomes if o.first_attempt),
        steps_n=len(outcomes),
        completed=sum(1 for r in records if r.completed),
        trials_n=len(records),
        junction_time_s=mean_s,
        junction_time_ci=ci,
        mean_attempts=(sum(o.attempts for o in outcomes) / len(outcomes)) if outcomes else None,
        failures=failures,
        seeds=tuple(r.seed for r in records),
        junctions=tuple(junction_rows(records, steps)),
    )


def evaluate(
    loaded: LoadedMission,
    *,
    trials: int,
    seed: int,
    executor: Executor,
    stop: StopRequest | None = None,
) -> Score:
    """Run the candidate's campaign (``trials`` trials, campaign seed ``seed``) and score it.

    A KeyboardInterrupt (Ctrl-C, SIGTERM through the command's handler)
    propagates: a candidate cut short is not scored, as its trials would no
    longer pair with the others'.
    """
    records: list[TrialRecord] = []
    run_campaign([loaded], trials=trials, seed=seed, executor=executor, records=records, stop=stop)
    return score_records(records, tbranch_meta(loaded))


def rank_key(score: Score, min_success: float, order: int) -> tuple[Any, ...]:
    """Sort key, best first: feasible, highest first-attempt rate, shortest junction time, earliest.

    Among candidates that miss the constraint, the one closest to it comes first.
    """
    time_s = score.junction_time_s if score.junction_time_s is not None else math.inf
    feasible = score.feasible(min_success)
    shortfall = 0.0 if feasible else -score.mission_success_rate
    return (not feasible, shortfall, -score.first_attempt_rate, time_s, order)
