"""Campaign throughput: T-branch trials per second on one job and on all cores.

Runs the ten course missions (``missions/course-*.yaml``) with ``--trials``
trials each (default 100: 1,000 T-branch trials), once inline on one job and
once on all cores, and prints one JSON document: ``trials_per_s`` and
``sim_s_per_wall_s`` for each, and ``scaling`` (all cores over one job).
Target: 1,000 trials in under 60 s on all cores of a 2-core machine.

    python bench/bench_campaign.py [--trials N] [--jobs J] [FILE ...]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from airo_mission.campaign import InlineExecutor, ProcessExecutor, default_jobs, run_campaign
from airo_mission.mission.loader import load_mission

REPO = Path(__file__).resolve().parent.parent


def _measure(missions, trials: int, executor) -> dict:
    started = time.perf_counter()
    with executor:
        doc = run_campaign(missions, trials=trials, seed=0, executor=executor)
    wall_s = time.perf_counter() - started  # includes worker start-up, as a user sees it
    n = doc["campaign"]["trials_run"]
    return {
        "executor": doc["campaign"]["executor"],
        "trials": n,
        "wall_s": round(wall_s, 3),
        "trials_per_s": round(n / wall_s, 2),
        "sim_s_per_wall_s": round(doc["campaign"]["sim_time_s"] / wall_s, 1),
        "first_attempt_rates": {m["name"]: m["first_attempt_rate"] for m in doc["missions"]},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="*", help="missions (default: missions/course-*.yaml)")
    parser.add_argument("--trials", type=int, default=100, help="trials per mission")
    parser.add_argument("--jobs", type=int, default=default_jobs(), help="jobs for the parallel run")
    args = parser.parse_args(argv)
    files = args.files or sorted(str(p) for p in (REPO / "missions").glob("course-*.yaml"))
    if not files:
        print("no missions found (missions/course-*.yaml)", file=sys.stderr)
        return 2
    missions = [load_mission(f) for f in files]
    one = _measure(missions, args.trials, InlineExecutor())
    many = _measure(missions, args.trials, ProcessExecutor(args.jobs) if args.jobs > 1 else InlineExecutor())
    same = one["first_attempt_rates"] == many["first_attempt_rates"]
    for run in (one, many):
        del run["first_attempt_rates"]
    doc = {
        "benchmark": "campaign",
        "missions": len(missions),
        "trials_per_mission": args.trials,
        "cpu_count": default_jobs(),
        "one_job": one,
        "all_cores": many,
        "scaling": round(many["trials_per_s"] / one["trials_per_s"], 2),
        "identical_rates": same,
        "target": "1,000 T-branch trials in under 60 s on all cores",
        "target_met": many["wall_s"] * 1000 / max(1, many["trials"]) < 60.0,
    }
    print(json.dumps(doc, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
