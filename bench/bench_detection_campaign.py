"""Campaign of the ten course missions with each detector: first-attempt T-branch success.

The course missions (``missions/course-*.yaml``) get the detector of every
tbranch step replaced (in memory, as ``campaign --detector`` does; the files
stay as they are), then dry-run ``--trials`` times each
through the campaign package (the real engine on the simulator, the same
seeds for every detector). Prints one JSON document: for each detector and
course the first-attempt rate with its Wilson 95% interval, the mission
success rate with retries, the median detection latency, and a paired
comparison with the first detector given (``paired_vs_first_detector``:
McNemar's exact test on the trials one of the two passed on the first
attempt and the other did not; the same seeds make the trials pairs).

    python bench/bench_detection_campaign.py [--trials N] [--jobs J] [--courses DH] [--detector NAME:k=v,...]...
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

from airo_mission.campaign import ProcessExecutor, default_jobs, run_campaign
from airo_mission.campaign.sweep import with_detector
from airo_mission.campaign.trial import TrialRecord
from airo_mission.mission.loader import LoadedMission, load_mission
from airo_mission.values import parse_detector

REPO = Path(__file__).resolve().parent.parent
DEFAULT_DETECTORS = [
    "moving_average:threshold_deg=1.0,min_samples=10",
    "moving_average:threshold_deg=0.8,min_samples=10",
    "sea_torque",
    "cusum",
]


def missions_with(detector: str, courses: str = "ABCDEFGHIJ") -> list[LoadedMission]:
    """The course missions with every T-branch detector replaced (``campaign --detector``)."""
    spec = parse_detector(detector)
    return [
        with_detector(load_mission(path), spec)
        for path in sorted((REPO / "missions").glob("course-?.yaml"))
        if path.stem[-1] in courses
    ]


def first_attempts(records: list[TrialRecord]) -> dict[tuple[int, int], bool]:
    """(mission, trial) → the first T-branch passed on its first attempt."""
    return {
        (r.mission_index, r.trial_index): bool(r.tbranches) and r.tbranches[0].first_attempt for r in records
    }


def mcnemar(base: dict[tuple[int, int], bool], new: dict[tuple[int, int], bool], mission: int) -> dict[str, Any]:
    """McNemar's test of two detectors on the same trials (same seeds): only the discordant pairs count.

    ``first_only``: trials the first detector (the baseline) passed on the
    first attempt and this one did not; ``this_only`` the reverse. The exact
    two-sided p is the binomial tail of the smaller count at 1/2.
    """
    keys = [k for k in base if k[0] == mission and k in new]
    b = sum(1 for k in keys if base[k] and not new[k])
    c = sum(1 for k in keys if new[k] and not base[k])
    n = b + c
    p = min(1.0, 2.0 * sum(math.comb(n, j) for j in range(min(b, c) + 1)) / 2.0**n) if n else 1.0
    return {"pairs": len(keys), "first_only": b, "this_only": c, "p_two_sided": p}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--jobs", type=int, default=default_jobs())
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--detector", action="append", help="NAME[:k=v,...] (repeatable); default: the paper's and ours")
    ap.add_argument("--courses", default="ABCDEFGHIJ", help="course letters to run (default: all ten)")
    args = ap.parse_args(argv)
    if not args.courses or set(args.courses) - set("ABCDEFGHIJ"):
        ap.error(f"--courses: letters A-J only, got {args.courses!r}")
    rows: list[dict[str, Any]] = []
    started = time.perf_counter()
    baseline: dict[tuple[int, int], bool] | None = None
    for det in args.detector or DEFAULT_DETECTORS:
        missions = missions_with(det, args.courses)
        records: list[TrialRecord] = []
        with ProcessExecutor(args.jobs) as ex:
            doc = run_campaign(missions, trials=args.trials, seed=args.seed, executor=ex, records=records)
        firsts = first_attempts(records)
        baseline = firsts if baseline is None else baseline
        courses = {}
        for i, m in enumerate(doc["missions"]):
            course = Path(str(m.get("mission", m.get("name", "?")))).stem.rsplit("-", 1)[-1]
            courses[course] = {
                key: m.get(key)
                for key in (
                    "first_attempt_rate", "first_attempt_ci", "per_attempt_rate", "per_attempt_ci",
                    "mission_success_rate", "mission_success_ci", "mean_attempts", "latency_s",
                    "false_triggers", "undetected_junctions", "traverse_failures",
                )
            }
            courses[course]["paired_vs_first_detector"] = mcnemar(baseline, firsts, i)
        rows.append({"detector": det, "courses": courses})
    json.dump(
        {"trials": args.trials, "seed": args.seed, "detectors": rows, "wall_s": round(time.perf_counter() - started, 1)},
        sys.stdout,
        indent=1,
    )
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
