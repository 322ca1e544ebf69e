"""Campaigns: Monte Carlo dry-runs that predict success rates, sweeps and executors.

``run_campaign(missions, trials=N, seed=S, executor=..., sweep=...)`` returns
the document ``airo-mission campaign --json`` prints. Trials run the real
engine on the simulator (``execute(..., record=False)``); nothing here
reimplements the engine.
"""

from airo_mission.campaign.campaign import MAX_TRIALS, plan_tasks, run_campaign
from airo_mission.campaign.executors import (
    DaskExecutor,
    Executor,
    InlineExecutor,
    ProcessExecutor,
    default_jobs,
    make_executor,
)
from airo_mission.campaign.seeds import trial_seed, trial_seeds
from airo_mission.campaign.stats import median_p95, wilson_interval
from airo_mission.campaign.sweep import Sweep, apply_parameter, parse_sweep, sweep_names
from airo_mission.campaign.trial import (
    TBranchOutcome,
    TrialRecord,
    TrialTask,
    record_from_run,
    run_task,
    tee_order,
)

__all__ = [
    "MAX_TRIALS",
    "plan_tasks",
    "run_campaign",
    "Executor",
    "InlineExecutor",
    "ProcessExecutor",
    "DaskExecutor",
    "default_jobs",
    "make_executor",
    "trial_seed",
    "trial_seeds",
    "median_p95",
    "wilson_interval",
    "Sweep",
    "apply_parameter",
    "parse_sweep",
    "sweep_names",
    "TBranchOutcome",
    "TrialRecord",
    "TrialTask",
    "record_from_run",
    "run_task",
    "tee_order",
]
