"""One Monte Carlo trial: a dry-run in memory, boiled down to a small picklable record.

The engine decides from sensor frames only; the record compares its
decisions with the simulator's ground truth (true contact losses and
traverses) to measure what a real run cannot: how long after the head really
lost contact the detector fired, triggers before the junction, junctions the
detector never saw and traverses that failed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from airo_mission.mission.loader import LoadedMission

__all__ = ["TBranchOutcome", "TrialRecord", "TrialTask", "record_from_run", "run_task"]

#: A detection this far before the true contact-loss point still counts as at
#: the junction (odometry and the loss point are both rounded to this).
_DISTANCE_TOLERANCE_M = 1e-3


@dataclass(frozen=True, slots=True)
class TBranchOutcome:
    """What one T-branch step of one trial came to."""

    step_index: int
    attempts: int
    passed: bool

    @property
    def first_attempt(self) -> bool:
        """Passed on the first attempt: the per-attempt success of Table III."""
        return self.passed and self.attempts == 1


@dataclass(frozen=True, slots=True)
class TrialRecord:
    """The outcome of one trial; everything a campaign aggregates, nothing more."""

    mission_index: int
    trial_index: int
    seed: int
    result: str
    reason: str | None
    tbranches: tuple[TBranchOutcome, ...]
    latencies_s: tuple[float, ...]
    false_triggers: int
    missed: int
    traverse_failures: int
    sim_time_s: float
    wall_time_s: float

    @property
    def completed(self) -> bool:
        return self.result == "completed"


@dataclass(frozen=True)
class TrialTask:
    """A batch of trials of one (possibly swept) mission, shipped to a worker."""

    mission_index: int
    loaded: LoadedMission
    trials: tuple[tuple[int, int], ...]  # (trial index, seed)
    point_index: int = -1  # -1: the mission as written; else the sweep point


def _tee_order(loaded: LoadedMission) -> list[int]:
    """Segment indices of the pipe's tees in travel order (the k-th T-branch step meets the k-th)."""
    if loaded.pipe is None:
        return []
    return [i for i, seg in enumerate(loaded.pipe.segments) if "tee" in type(seg).model_fields]


def _losses_by_tee(ground_truth: Mapping[str, Any], tees: Sequence[int]) -> dict[int, list[dict]]:
    """Contact losses grouped by tee ordinal, whether the sim numbers tees by segment or ordinal."""
    losses = list(ground_truth.get("contact_losses") or [])
    out: dict[int, list[dict]] = {}
    for loss in losses:
        idx = int(loss.get("tee_index", 0))
        ordinal = tees.index(idx) if idx in tees else idx
        out.setdefault(ordinal, []).append(loss)
    for items in out.values():
        items.sort(key=lambda x: float(x["t_s"]))
    return out


def record_from_run(
    summary: Mapping[str, Any],
    ground_truth: Mapping[str, Any],
    *,
    tees: Sequence[int] = (),
    mission_index: int = 0,
    trial_index: int = 0,
    seed: int = 0,
) -> TrialRecord:
    """Boil a run's summary and the sim's ground truth down to a :class:`TrialRecord`."""
    losses = _losses_by_tee(ground_truth, tees)
    outcomes: list[TBranchOutcome] = []
    latencies: list[float] = []
    false_triggers = missed = 0
    tbranch_steps = [s for s in summary.get("steps", []) if s.get("kind") == "tbranch"]
    for ordinal, step in enumerate(tbranch_steps):
        attempts = int(step.get("attempts") or 0)
        if attempts > 0:
            outcomes.append(
                TBranchOutcome(int(step["index"]), attempts, step.get("result") == "completed")
            )
        tee_losses = losses.get(ordinal, [])
        loss_point_m = min((float(x["distance_m"]) for x in tee_losses), default=None)
        answered: set[int] = set()
        for det in sorted(step.get("detections") or [], key=lambda d: float(d["t_s"])):
            t_det, d_det = float(det["t_s"]), float(det["distance_m"])
            before = [k for k, x in enumerate(tee_losses) if float(x["t_s"]) <= t_det]
            if (
                not before
                or loss_point_m is None
                or d_det < loss_point_m - _DISTANCE_TOLERANCE_M
            ):
                false_triggers += 1  # fired before the head reached the junction
                continue
            k = before[-1]
            if k in answered:
                continue  # a second trigger on the same contact loss is not a new latency
            answered.add(k)
            latencies.append(t_det - float(tee_losses[k]["t_s"]))
        missed += len(tee_losses) - len(answered)
    traverse_failures = sum(1 for t in ground_truth.get("traverses") or [] if not t.get("passed"))
    return TrialRecord(
        mission_index=mission_index,
        trial_index=trial_index,
        seed=seed,
        result=str(summary.get("result")),
        reason=summary.get("reason"),
        tbranches=tuple(outcomes),
        latencies_s=tuple(latencies),
        false_triggers=false_triggers,
        missed=missed,
        traverse_failures=traverse_failures,
        sim_time_s=float(summary.get("sim_time_s") or 0.0),
        wall_time_s=float(summary.get("wall_time_s") or 0.0),
    )


def run_task(task: TrialTask) -> list[TrialRecord]:
    """Run a batch of trials on the sim backend, in memory; one record per trial, in order."""
    from airo_mission.engine.runner import execute  # the engine pulls in the backends lazily

    tees = _tee_order(task.loaded)
    records = []
    for trial_index, seed in task.trials:
        result = execute(task.loaded, backend_name="sim", seed=seed, record=False)
        records.append(
            record_from_run(
                result.summary,
                result.ground_truth or {},
                tees=tees,
                mission_index=task.mission_index,
                trial_index=trial_index,
                seed=seed,
            )
        )
    return records
