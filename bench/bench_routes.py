"""A long route as a newcomer writes it: does the branch turn pass first time, and the mission end?

Runs ``missions/long-main.yaml`` (44 m of 4 in main: two tees passed
straight, a 45° bend, the turn into the branch of the tee at 40 m, written
with the examples' ``search_m: 0.5`` and five attempts) for ``--trials``
seeded trials (default 200) on the simulator, and prints one JSON document:
per T-branch step its exit, chainage, first-attempt rate with its Wilson
95 % interval and mean attempts; the branch turn's figures; mission success
with its interval. Targets (issue 26): branch first attempt >= 0.90,
mission success >= 0.99. The engine's search window follows the odometry's
uncertainty (airo_mission/engine/search_window.py); nothing here tunes it.

    python bench/bench_routes.py [--trials N] [--jobs J] [--seed S] [FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from airo_mission.campaign import InlineExecutor, ProcessExecutor, default_jobs, run_campaign
from airo_mission.mission.loader import load_mission

REPO = Path(__file__).resolve().parent.parent
TARGET_BRANCH_FIRST = 0.90
TARGET_MISSION = 0.99


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", nargs="?", default=str(REPO / "missions" / "long-main.yaml"))
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--jobs", type=int, default=default_jobs())
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    loaded = load_mission(args.file)
    executor = ProcessExecutor(args.jobs) if args.jobs > 1 else InlineExecutor()
    started = time.perf_counter()
    with executor:
        doc = run_campaign([loaded], trials=args.trials, seed=args.seed, executor=executor)
    wall_s = time.perf_counter() - started
    m = doc["missions"][0]
    steps = m["tbranch_steps"]
    branch = [s for s in steps if s.get("exit", "branch") != "main" and not s.get("passed_straight")]
    turn = branch[-1] if branch else None
    out = {
        "benchmark": "routes",
        "mission": loaded.mission.name,
        "trials": doc["campaign"]["trials_run"],
        "seed": args.seed,
        "wall_s": round(wall_s, 1),
        "load_1min": round(os.getloadavg()[0], 2),
        "tbranch_steps": steps,
        "branch_first_attempt_rate": None if turn is None else turn["first_attempt_rate"],
        "branch_first_attempt_ci": None if turn is None else turn["first_attempt_ci"],
        "mission_success_rate": m["mission_success_rate"],
        "mission_success_ci": m["mission_success_ci"],
        "results": m["results"],
        "failing_trials": m["failing_trials"],
        "targets": {"branch_first_attempt": TARGET_BRANCH_FIRST, "mission_success": TARGET_MISSION},
    }
    out["pass"] = bool(turn and turn["first_attempt_rate"] is not None and turn["first_attempt_rate"] >= TARGET_BRANCH_FIRST
                       and (m["mission_success_rate"] or 0) >= TARGET_MISSION)
    json.dump(out, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
