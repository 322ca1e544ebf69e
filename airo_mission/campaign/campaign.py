"""A campaign: many seeded dry-runs of several missions, optionally over a sweep.

Trials are cut into small batches (a batch is one task for the executor),
all missions and sweep points go to the executor at once so every worker
stays busy, and the records come back in task order. The result is the
document ``airo-mission campaign --json`` prints.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

from airo_mission.campaign.aggregate import aggregate_mission
from airo_mission.campaign.executors import Executor, InlineExecutor
from airo_mission.campaign.seeds import check_campaign_seed, trial_seeds
from airo_mission.campaign.sweep import Sweep, apply_parameter, check_sweep
from airo_mission.campaign.trial import TrialRecord, TrialTask, run_task
from airo_mission.engine.signals import StopRequest
from airo_mission.errors import ConfigError
from airo_mission.mission.loader import LoadedMission

__all__ = ["MAX_TRIALS", "plan_tasks", "run_campaign"]

#: Upper bound on trials per mission and sweep point (a typo guard, not a limit of the method).
MAX_TRIALS = 1_000_000
_MAX_BATCH = 25


def _batch_size(total_trials: int, workers: int) -> int:
    """Small enough for eight tasks per worker (load balance), big enough to amortise pickling."""
    if workers <= 1:
        return 1
    return max(1, min(_MAX_BATCH, total_trials // (8 * workers)))


def plan_tasks(
    missions: Sequence[LoadedMission],
    trials: int,
    seed: int,
    sweep: Sweep | None = None,
    workers: int = 1,
) -> list[TrialTask]:
    """Every task of the campaign: the missions as written, then each sweep point."""
    variants: list[tuple[int, int, LoadedMission]] = []  # (point, mission, loaded)
    for m, loaded in enumerate(missions):
        variants.append((-1, m, loaded))
    if sweep is not None:
        for p, value in enumerate(sweep.values):
            for m, loaded in enumerate(missions):
                variants.append((p, m, apply_parameter(loaded, sweep.name, value)))
    size = _batch_size(trials * len(variants), workers)
    seeds = {m: trial_seeds(seed, m, trials) for m in range(len(missions))}
    tasks = []
    for point, m, loaded in variants:
        pairs = [(k, seeds[m][k]) for k in range(trials)]
        for start in range(0, trials, size):
            tasks.append(TrialTask(m, loaded, tuple(pairs[start : start + size]), point))
    return tasks


def tbranch_meta(loaded: LoadedMission) -> dict[int, dict[str, Any]]:
    """What the mission says of each T-branch step: its exit, and with a pipe map the tee's chainage and name.

    The k-th T-branch step meets the k-th tee (as the engine pairs them); a
    tee entered from the main line and left by the main line is passed straight.
    """
    from airo_mission.mission.chainage import tee_spans
    from airo_mission.mission.model import step_kind, step_params
    from airo_mission.mission.pipe import feature_label

    tees = tee_spans(loaded.pipe) if loaded.pipe is not None else []
    meta: dict[int, dict[str, Any]] = {}
    for index, step in enumerate(loaded.mission.steps):
        if step_kind(step) != "tbranch":
            continue
        k = len(meta)
        tee = tees[k] if k < len(tees) else None
        meta[index] = {
            "exit": str(getattr(step_params(step), "exit", "")) or None,
            "passed_straight": tee is not None and not tee.params.turns,
            "chainage_m": None if tee is None else round(tee.start_m, 3),
            "name": (feature_label(tee.params) or None) if tee is not None else None,  # the pipe file's id and name
        }
    return meta


def _mission_entry(loaded: LoadedMission, records: list[TrialRecord]) -> dict[str, Any]:
    return {"mission": loaded.path, "name": loaded.mission.name, **aggregate_mission(records, tbranch_meta(loaded))}


def _sweep_section(missions: Sequence[LoadedMission], sweep: Sweep,
                   grouped: dict[tuple[int, int], list[TrialRecord]]) -> dict[str, Any]:
    return {
        "name": sweep.name,
        "kind": sweep.kind,
        "values": list(sweep.values),
        "missions": [
            {
                "mission": loaded.path,
                "name": loaded.mission.name,
                "points": [
                    {"value": value, **aggregate_mission(grouped.get((p, m), []), tbranch_meta(loaded))}
                    for p, value in enumerate(sweep.values)
                ],
            }
            for m, loaded in enumerate(missions)
        ],
    }


def _check(missions: Sequence[LoadedMission], trials: int, seed: int, sweep: Sweep | None) -> None:
    if not missions:
        raise ConfigError("a campaign needs at least one mission")
    if not 1 <= trials <= MAX_TRIALS:
        raise ConfigError(f"--trials must be between 1 and {MAX_TRIALS}, got {trials}")
    check_campaign_seed(seed)
    if sweep is not None:
        check_sweep(list(missions), sweep)


def run_campaign(
    missions: Sequence[LoadedMission],
    *,
    trials: int,
    seed: int = 0,
    executor: Executor | None = None,
    sweep: Sweep | None = None,
    progress: bool = False,
    records: list[TrialRecord] | None = None,
    keep_partial: bool = False,
    stop: StopRequest | None = None,
) -> dict[str, Any]:
    """Run the campaign and return its JSON document (missions in the order given).

    ``keep_partial``: a KeyboardInterrupt (Ctrl-C, or the command's SIGTERM
    handler) stops the workers and returns the document of the batches that
    had finished, with ``"partial": true`` (a batch cut short is left out
    whole, so every counted trial ran to its end); otherwise it propagates.
    ``stop``: the command's stop flag; a batch that ends after it was set is
    not counted (a trial in this process may have ended as "interrupted").

    ``progress`` shows a tqdm bar on stderr. Identical inputs give identical
    ``missions`` and ``sweep`` sections whatever the executor. ``records``, if
    given, receives every trial's record (in task order): two campaigns with
    the same seed run the same trial seeds, so their records pair up for a
    paired comparison (``bench/bench_detection_campaign.py``).
    """
    _check(missions, trials, seed, sweep)
    executor = executor or InlineExecutor()
    tasks = plan_tasks(missions, trials, seed, sweep, executor.workers)

    from tqdm import tqdm

    bar = tqdm(
        total=sum(len(t.trials) for t in tasks),
        unit="trial",
        desc="campaign",
        file=sys.stderr,
        disable=not progress,
        leave=False,
        dynamic_ncols=True,
    )
    started = time.perf_counter()
    index_of = {id(task): i for i, task in enumerate(tasks)}
    finished: dict[int, list[TrialRecord]] = {}

    def done(task: TrialTask, batch: list[TrialRecord]) -> None:
        if stop is not None and stop.requested:
            raise KeyboardInterrupt  # the in-process runner turned the signal into an interrupted trial
        finished[index_of[id(task)]] = batch
        bar.update(len(task.trials))

    partial = False
    try:
        executor.map(run_task, tasks, done)
    except KeyboardInterrupt:
        if not keep_partial:
            raise
        partial = True
    finally:
        bar.close()
    wall_s = time.perf_counter() - started

    grouped: dict[tuple[int, int], list[TrialRecord]] = {}
    for i in sorted(finished):
        task = tasks[i]
        grouped.setdefault((task.point_index, task.mission_index), []).extend(finished[i])
    all_records = [r for i in sorted(finished) for r in finished[i]]
    if records is not None:
        records.extend(all_records)
    doc: dict[str, Any] = {
        "partial": partial,
        "campaign": {
            "trials": trials,
            "seed": seed,
            "executor": executor.describe(),
            "trials_run": len(all_records),
            "sim_time_s": sum(r.sim_time_s for r in all_records),
            "wall_time_s": wall_s,
        },
        "missions": [
            _mission_entry(loaded, grouped.get((-1, m), [])) for m, loaded in enumerate(missions)
        ],
    }
    if sweep is not None:
        doc["campaign"]["sweep"] = {"name": sweep.name, "values": list(sweep.values)}
        doc["sweep"] = _sweep_section(missions, sweep, grouped)
    return doc
