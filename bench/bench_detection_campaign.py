"""Campaign of the ten course missions with each detector: first-attempt T-branch success.

The course missions (``missions/course-*.yaml``) are rewritten with the
detector of every tbranch step replaced (the mission text is changed in
memory; the files stay as they are), then dry-run ``--trials`` times each
through the campaign package (the real engine on the simulator, the same
seeds for every detector). Prints one JSON document: for each detector and
course the first-attempt rate with its Wilson 95% interval, the mission
success rate with retries, and the median detection latency.

    python bench/bench_detection_campaign.py [--trials N] [--jobs J] [--courses DH] [--detector NAME:k=v,...]...
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path
from typing import Any

from airo_mission.campaign import ProcessExecutor, default_jobs, run_campaign
from airo_mission.mission.loader import LoadedMission, load_mission_text

REPO = Path(__file__).resolve().parent.parent
DEFAULT_DETECTORS = [
    "moving_average:threshold_deg=1.0,min_samples=10",
    "moving_average:threshold_deg=0.8,min_samples=10",
    "sea_torque",
    "cusum",
]
_DETECTOR_LINE = re.compile(r"detector: \{[^\n]*\}\}")


def _spec(text: str) -> tuple[str, dict[str, float]]:
    name, _, rest = text.partition(":")
    params: dict[str, float] = {}
    for item in filter(None, rest.split(",")):
        k, _, v = item.partition("=")
        params[k.strip()] = float(v) if "." in v else int(v)
    return name.strip(), params


def _flow(params: dict[str, float]) -> str:
    return "{" + ", ".join(f"{k}: {v}" for k, v in params.items()) + "}"


def missions_with(detector: str, courses: str = "ABCDEFGHIJ") -> list[LoadedMission]:
    name, params = _spec(detector)
    out = []
    for path in sorted((REPO / "missions").glob("course-?.yaml")):
        if path.stem[-1] not in courses:
            continue
        text = path.read_text(encoding="utf-8")
        new, n = _DETECTOR_LINE.subn(f"detector: {{{name}: {_flow(params)}}}", text)
        if n != 1:
            raise SystemExit(f"{path}: expected one detector line, found {n}")
        out.append(load_mission_text(new, str(path), path.parent))
    return out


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
    for det in args.detector or DEFAULT_DETECTORS:
        missions = missions_with(det, args.courses)
        with ProcessExecutor(args.jobs) as ex:
            doc = run_campaign(missions, trials=args.trials, seed=args.seed, executor=ex)
        courses = {}
        for m in doc["missions"]:
            course = Path(str(m.get("mission", m.get("name", "?")))).stem.rsplit("-", 1)[-1]
            courses[course] = {
                key: m.get(key)
                for key in (
                    "first_attempt_rate", "first_attempt_ci", "per_attempt_rate", "per_attempt_ci",
                    "mission_success_rate", "mission_success_ci", "mean_attempts", "latency_s",
                    "false_triggers", "missed", "traverse_failures",
                )
            }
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
