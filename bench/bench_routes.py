"""A long route as a newcomer writes it: does the branch turn pass first time, and the mission end?

Runs ``missions/long-main.yaml`` (44 m of 4 in main: two tees passed
straight, a 45° bend, the turn into the branch of the tee at 40 m, written
with the examples' ``search_m: 0.5`` and five attempts) for ``--trials``
seeded trials (default 200) per campaign seed (``--seeds 0,1``: the spread
between seeds) on the simulator, and prints one JSON document: per seed and
T-branch step its exit, chainage, first-attempt rate with its Wilson 95 %
interval, mean attempts and the causes of failed attempts; the branch
turn's figures; mission success with its interval; pooled over the seeds. Targets (issue 26): branch first attempt >= 0.90,
mission success >= 0.99. The engine's search window follows the odometry's
uncertainty (airo_mission/engine/search_window.py); nothing here tunes it.

    python bench/bench_routes.py [--trials N] [--jobs J] [--seeds S,S...] [FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from airo_mission.campaign import InlineExecutor, ProcessExecutor, default_jobs, run_campaign
from airo_mission.campaign.stats import rate, wilson_interval
from airo_mission.mission.loader import load_mission

REPO = Path(__file__).resolve().parent.parent
TARGET_BRANCH_FIRST = 0.90
TARGET_MISSION = 0.99


def _one(loaded, trials: int, seed: int, jobs: int) -> dict:
    """One campaign of ``trials`` seeded trials: the branch turn's row and the mission's success."""
    executor = ProcessExecutor(jobs) if jobs > 1 else InlineExecutor()
    started = time.perf_counter()
    with executor:
        doc = run_campaign([loaded], trials=trials, seed=seed, executor=executor)
    m = doc["missions"][0]
    steps = m["tbranch_steps"]
    turns = [s for s in steps if not s.get("passed_straight")]
    turn = turns[-1] if turns else None
    return {
        "seed": seed,
        "trials": doc["campaign"]["trials_run"],
        "wall_s": round(time.perf_counter() - started, 1),
        "tbranch_steps": steps,
        "branch_first_attempt_rate": None if turn is None else turn["first_attempt_rate"],
        "branch_first_attempt_ci": None if turn is None else turn["first_attempt_ci"],
        "branch_first_ok": 0 if turn is None else round(turn["first_attempt_rate"] * turn["trials"]),
        "branch_n": 0 if turn is None else turn["trials"],
        "mission_success_rate": m["mission_success_rate"],
        "mission_success_ci": m["mission_success_ci"],
        "completed": m["results"].get("completed", 0),
        "results": m["results"],
        "failing_trials": m["failing_trials"],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", nargs="?", default=str(REPO / "missions" / "long-main.yaml"))
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--jobs", type=int, default=default_jobs())
    parser.add_argument("--seeds", default="0", help="campaign seeds, comma-separated: the spread between them")
    args = parser.parse_args(argv)
    loaded = load_mission(args.file)
    runs = [_one(loaded, args.trials, int(seed), args.jobs) for seed in args.seeds.split(",")]
    first_ok, n = sum(r["branch_first_ok"] for r in runs), sum(r["branch_n"] for r in runs)
    completed, trials = sum(r["completed"] for r in runs), sum(r["trials"] for r in runs)
    rates = [r["branch_first_attempt_rate"] for r in runs if r["branch_first_attempt_rate"] is not None]
    pooled = {
        "trials": trials,
        "branch_first_attempt_rate": rate(first_ok, n),
        "branch_first_attempt_ci": list(wilson_interval(first_ok, n)) if n else None,
        "branch_first_attempt_spread": [min(rates), max(rates)] if rates else None,  # between the seeds
        "mission_success_rate": rate(completed, trials),
        "mission_success_ci": list(wilson_interval(completed, trials)) if trials else None,
    }
    out = {
        "benchmark": "routes",
        "mission": loaded.mission.name,
        "load_1min": round(os.getloadavg()[0], 2),
        "runs": runs,
        "pooled": pooled,
        "targets": {"branch_first_attempt": TARGET_BRANCH_FIRST, "mission_success": TARGET_MISSION},
    }
    out["pass"] = bool(pooled["branch_first_attempt_rate"] is not None
                       and pooled["branch_first_attempt_rate"] >= TARGET_BRANCH_FIRST
                       and (pooled["mission_success_rate"] or 0) >= TARGET_MISSION)
    json.dump(out, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
