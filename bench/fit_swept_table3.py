"""Fit the swept calibrated profile's two parameters to Table III; prints one JSON document.

The swept turn model (``airo-5.2-swept``, docs/simulator.md) leaves D with
no late turns, so its Table III rate rests on the Δψ2 step; the calibrated
``airo-5.2-swept-table3`` fits the rubber's unloading share (a campaign per
grid value: it acts inside the run) and the roll's miss probability (exact
on top of each, campaign/paper_fit.py). Every grid value runs the ten course
missions with the same trial seeds.

Usage: ``python bench/fit_swept_table3.py [--trials 200] [--seeds 0 1 2] [--jobs 2] [--grid 0.35 0.4 ...]``
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from airo_mission.campaign.paper_fit import fit_grid_report
from airo_mission.campaign.paper_runs import course_results, default_missions

DEFAULT_GRID = (0.3, 0.35, 0.375, 0.4, 0.425, 0.45, 0.5, 0.6, 1.0)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=200)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--grid", type=float, nargs="+", default=list(DEFAULT_GRID))
    args = p.parse_args(argv)
    if args.trials <= 0 or args.jobs <= 0 or any(not 0.0 < g <= 1.0 for g in args.grid):
        print("error: --trials and --jobs must be positive and every --grid value in (0, 1]", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    results: dict[float, Any] = {}
    for value in args.grid:
        values = {"swept_turn_model": 1.0, "rubber_unloading_share": value}
        results[value] = course_results(default_missions(), trials=args.trials, seeds=args.seeds, jobs=args.jobs,
                                        values=values)
    report = fit_grid_report("rubber_unloading_share", results)
    report["results"] = {f"{v:g}": {c: {"passed": r["passed"], "n": r["n"]} for c, r in res.items()}
                         for v, res in results.items()}
    report["trials_per_course_and_seed"], report["seeds"] = args.trials, args.seeds
    report["commit"] = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                      cwd=Path(__file__).resolve().parent, check=False).stdout.strip()
    report["wall_time_s"] = round(time.perf_counter() - t0, 1)
    print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
