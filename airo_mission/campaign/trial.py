"""One Monte Carlo trial: a dry-run in memory, boiled down to a small picklable record.

The engine decides from sensor frames only; the record compares its
decisions with the simulator's ground truth (true contact losses and
traverses) to measure what a real run cannot: how long after the head really
lost contact the detector fired, triggers before the junction, junctions the
detector never saw and traverses that failed.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from airo_mission.engine.view import fold
from airo_mission.engine.view_records import Attempt
from airo_mission.mission.loader import LoadedMission

__all__ = [
    "TBranchOutcome",
    "TrialRecord",
    "TrialTask",
    "FAILURE_CAUSES",
    "ATTEMPT_CAUSES",
    "attempt_causes",
    "failure_cause",
    "record_from_run",
    "run_task",
    "tee_order",
]

#: Why a trial did not complete, in the order tables list them (docs/campaigns.md, "Failures by cause").
FAILURE_CAUSES = (
    "late_trigger", "false_trigger", "missed_junction", "traction", "tracking", "timeout", "stall", "fault",
    "interrupted", "other",
)
#: Why one T-branch attempt failed, in the order tables list them (docs/campaigns.md, "Per junction").
ATTEMPT_CAUSES = (
    "missed_junction", "false_trigger", "late_trigger", "traction", "tracking", "timeout", "stall", "operator", "other",
)
_OPERATOR = frozenset({"retry", "skip", "abort"})
_TRAVERSE_CAUSE = {"late": "late_trigger", "false_trigger": "false_trigger", "traction": "traction", "tracking": "tracking"}
_LAST_EVENT = re.compile(r"(?:last: |\): )([a-z_]+):")

#: A detection this far before the true contact-loss point still counts as at
#: the junction (odometry and the loss point are both rounded to this).
_DISTANCE_TOLERANCE_M = 1e-3


@dataclass(frozen=True, slots=True)
class TBranchOutcome:
    """What one T-branch step of one trial came to."""

    step_index: int
    attempts: int
    passed: bool
    #: how long the step took, retries included (the summary's ``duration_s``): the time the junction cost
    duration_s: float = 0.0
    #: the cause of each failed attempt, in order (one of :data:`ATTEMPT_CAUSES`); len = attempts - passed
    attempt_causes: tuple[str, ...] = ()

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
    #: true contact losses the detector never answered (sim ground truth): not the missed_junction cause
    undetected_junctions: int
    traverse_failures: int
    sim_time_s: float
    wall_time_s: float
    #: one of :data:`FAILURE_CAUSES` when the mission did not complete, else None
    failure_cause: str | None = None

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


def tee_order(loaded: LoadedMission) -> list[int]:
    """Segment indices of the pipe's tees in travel order (the k-th T-branch step meets the k-th)."""
    if loaded.pipe is None:
        return []
    return [i for i, seg in enumerate(loaded.pipe.segments) if "tee" in type(seg).model_fields]


def _losses_by_tee(ground_truth: Mapping[str, Any], tees: Sequence[int], key: str = "contact_losses"
                   ) -> dict[int, list[dict]]:
    """Contact losses (or traverses) grouped by tee ordinal, whether the sim numbers tees by segment or ordinal."""
    out: dict[int, list[dict]] = {}
    for loss in ground_truth.get(key) or []:
        idx = int(loss.get("tee_index", 0))
        ordinal = list(tees).index(idx) if idx in tees else idx
        out.setdefault(ordinal, []).append(loss)
    for items in out.values():
        items.sort(key=lambda x: float(x["t_s"]))
    return out


def _attempt_windows(attempts: Sequence[Attempt]) -> list[tuple[int, float, float]]:
    """``(attempt, start_s, end_s)`` of each armed attempt of a step: from its arming to the next arming."""
    armed = sorted((a.attempt, a.armed_t_s) for a in attempts if a.armed_t_s is not None)
    armed.sort(key=lambda a: a[1])
    return [
        (attempt, t0, armed[i + 1][1] if i + 1 < len(armed) else float("inf"))
        for i, (attempt, t0) in enumerate(armed)
    ]


def _classify_attempts(
    step: Mapping[str, Any],
    windows: list[tuple[int, float, float]],
    tee_losses: list[dict],
) -> tuple[list[float], int, int]:
    """Latencies, false triggers and missed junctions of one T-branch step, attempt by attempt.

    In each attempt (from arming to the next arming): a trigger after a true
    contact loss, at or past the loss point, gives a latency; a trigger before
    it is a false trigger; a contact loss with no trigger is a missed junction.
    A contact loss that comes after a false trigger (the traverse carried the
    head on to the opening) is part of that failure, not a second one.
    """
    latencies: list[float] = []
    false_triggers = missed = 0
    detections = sorted(step.get("detections") or [], key=lambda d: float(d["t_s"]))
    for attempt, t0, t1 in windows:
        dets = [
            d for d in detections
            if (int(d["attempt"]) == attempt if "attempt" in d else t0 <= float(d["t_s"]) < t1)
        ]
        losses = [x for x in tee_losses if t0 <= float(x["t_s"]) < t1]
        if not dets:
            missed += 1 if losses else 0
            continue
        for det in dets:
            t_det, d_det = float(det["t_s"]), float(det["distance_m"])
            before = [
                x for x in losses
                if float(x["t_s"]) <= t_det
                and d_det >= float(x["distance_m"]) - _DISTANCE_TOLERANCE_M
            ]
            if before:
                latencies.append(t_det - float(before[-1]["t_s"]))
                break  # the trigger that started this attempt's traverse
            false_triggers += 1  # fired before the head reached the opening
            break
    return latencies, false_triggers, missed


def _cause_of_attempt(trigger: str, traverses: list[dict]) -> str:
    """One failed attempt: the simulator's judgement of its traverse, else the engine's failure event."""
    failed = [t for t in traverses if not t.get("passed")]
    if failed:
        cause = _TRAVERSE_CAUSE.get(str(failed[-1].get("reason")))
        if cause:
            return cause
    if trigger == "missed_junction":
        return "missed_junction"
    if trigger in _OPERATOR or trigger.startswith("operator"):
        return "operator"
    if "timeout" in trigger:
        return "timeout"
    return "stall" if "stalled" in trigger else "other"


def attempt_causes(attempts: Sequence[Attempt], tee_traverses: Sequence[Mapping[str, Any]]) -> tuple[str, ...]:
    """The cause of every failed attempt of one T-branch step, in order (one per failed attempt).

    ``attempts``: the step's attempts as the run's one fold has them
    (``RunView.step_attempts``, engine/view_records.py). An attempt runs from
    the previous failure (or the step's start) to its own end; the simulator's
    traverses in that span say why it failed physically (late, false trigger,
    traction, tracking), else the trigger that ended it names it.
    """
    causes, since = [], -1.0
    for a in attempts:
        if not a.failed or a.ended_t_s is None:
            continue
        t_fail = a.ended_t_s
        spanned = [dict(t) for t in tee_traverses if since < float(t["t_s"]) <= t_fail]
        causes.append(_cause_of_attempt(a.end_trigger, spanned))
        since = t_fail
    return tuple(causes)


def failure_cause(summary: Mapping[str, Any], ground_truth: Mapping[str, Any]) -> str | None:
    """Why a trial did not complete, from its summary and the simulator's judgement of its traverses.

    A fault or an interruption is that. Otherwise the event that ended the
    last attempt decides (the mission reason ends in ``last: EVENT: ...`` or
    ``step N (kind): EVENT: ...``): ``missed_junction`` is a missed junction;
    when the last traverse the simulator decided failed, its physical reason
    (``late`` → late_trigger, ``false_trigger``, ``traction``, ``tracking``) is the cause,
    whatever the engine then saw (a stall, an overload, a tracking error);
    a ``*timeout`` event is a timeout; a ``*stalled`` one a stall.
    """
    result = str(summary.get("result"))
    if result == "completed":
        return None
    if result in ("faulted", "interrupted"):
        return "fault" if result == "faulted" else "interrupted"
    reason = str(summary.get("reason") or "")
    match = _LAST_EVENT.search(reason)
    event = match.group(1) if match else ""
    if event == "missed_junction":
        return "missed_junction"
    traverses = list(ground_truth.get("traverses") or [])
    if traverses and not traverses[-1].get("passed"):
        cause = _TRAVERSE_CAUSE.get(str(traverses[-1].get("reason")))
        if cause:
            return cause
    if "timeout" in event or "timeout" in reason:
        return "timeout"
    if "stalled" in event:
        return "stall"
    return "other"


def record_from_run(
    summary: Mapping[str, Any],
    ground_truth: Mapping[str, Any],
    events: Sequence[dict[str, Any]] = (),
    *,
    tees: Sequence[int] = (),
    mission_index: int = 0,
    trial_index: int = 0,
    seed: int = 0,
) -> TrialRecord:
    """Boil a run's summary, events and the sim's ground truth down to a :class:`TrialRecord`.

    The k-th T-branch step of the mission meets the k-th tee of the pipe
    (``tees`` lists the tees' segment indices in travel order). The attempts
    come from the run's one fold of ``events`` (RunView, engine/view.py), as
    the observations and the report have them.
    """
    view = fold(events)
    losses = _losses_by_tee(ground_truth, tees)
    traverses = _losses_by_tee(ground_truth, tees, "traverses")
    outcomes: list[TBranchOutcome] = []
    latencies: list[float] = []
    false_triggers = missed = 0
    tbranch_steps = [s for s in summary.get("steps", []) if s.get("kind") == "tbranch"]
    for ordinal, step in enumerate(tbranch_steps):
        attempts = int(step.get("attempts") or 0)
        if attempts <= 0 or step.get("result") == "not_reached":
            continue
        passed = step.get("result") == "completed"
        attempts_of = view.step_attempts(int(step["index"]))
        causes = attempt_causes(attempts_of, traverses.get(ordinal, []))
        failed_n = attempts - (1 if passed else 0)  # every failed attempt has exactly one cause
        causes = (causes + ("other",) * failed_n)[:failed_n]
        outcomes.append(
            TBranchOutcome(int(step["index"]), attempts, passed, float(step.get("duration_s") or 0.0), causes)
        )
        windows = _attempt_windows(attempts_of)
        lat, false_n, missed_n = _classify_attempts(step, windows, losses.get(ordinal, []))
        latencies += lat
        false_triggers += false_n
        missed += missed_n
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
        undetected_junctions=missed,
        traverse_failures=traverse_failures,
        sim_time_s=float(summary.get("sim_time_s") or 0.0),
        wall_time_s=float(summary.get("wall_time_s") or 0.0),
        failure_cause=failure_cause(summary, ground_truth),
    )


def run_task(task: TrialTask) -> list[TrialRecord]:
    """Run a batch of trials on the sim backend, in memory; one record per trial, in order."""
    from airo_mission.engine.session import execute  # the engine pulls in the backends lazily

    tees = tee_order(task.loaded)
    records = []
    for trial_index, seed in task.trials:
        result = execute(task.loaded, backend_name="sim", seed=seed, record=False)
        records.append(
            record_from_run(
                result.summary,
                result.ground_truth or {},
                result.events,
                tees=tees,
                mission_index=task.mission_index,
                trial_index=trial_index,
                seed=seed,
            )
        )
    return records
