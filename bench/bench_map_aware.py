"""The map-aware T-branch strategy on the simulator: first attempts, late triggers, false triggers per approach.

Runs the real engine on the simulator (``execute``, as the campaign does) for
each course mission, rewritten in memory with the map-aware settings
(``arm_window_m``, ``approach_speed_mps``, ``false_trigger_budget``; the
files are unchanged), or a mission file as given (``--as-is``), and classifies
every attempt by the simulator's ground truth: each decided traverse is
``passed``, ``late`` (the head past the point of no return when the joint
started to bend), ``traction`` or ``false_trigger`` (the switch before the
contact loss); an attempt with no traverse missed the junction. Seeds are
``--seed`` + trial index, the same for every configuration (paired).

    python bench/bench_map_aware.py [--courses DH] [--trials 200] [--window-m 0.1]
        [--approach-speed 0.025] [--budget 0.01] [--detector moving_average] [--jobs 2] [--as-is FILE ...]
        [--map-offsets -0.1 0 0.1]

``--map-offsets`` runs every configuration once per as-built error of the
pipe against its map (the simulator's ``as_built.offset_m``: the true tee
that much further along than mapped; the engine plans with the map), named
``<config>@<offset>``.

Prints one JSON document: per mission ``first_attempt`` (rate and Wilson 95%
interval, and the first attempts by cause), ``attempts`` (counts by cause),
``late_per_attempt``, ``false_triggers_per_approach``, ``mission_success``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from airo_mission.campaign.stats import wilson_interval
from airo_mission.campaign.sweep import apply_parameter
from airo_mission.engine.session import execute
from airo_mission.mission.loader import load_mission_text

MISSIONS = Path(__file__).resolve().parent.parent / "missions"


def map_aware_text(course: str, window_m: float, speed_mps: float | None, budget: float | None,
                   detector: str | None) -> str:
    """The course mission with the map-aware fields added to its tbranch step (after its ``retry:`` line)."""
    text = (MISSIONS / f"course-{course}.yaml").read_text(encoding="utf-8")
    extra = [f"      arm_window_m: {window_m}"]
    if speed_mps is not None:
        extra.append(f"      approach_speed_mps: {speed_mps}")
    if budget is not None:
        extra.append(f"      false_trigger_budget: {budget}")
    lines = []
    for line in text.splitlines():
        if detector is not None and line.startswith("      detector:"):
            line = f"      detector: {{{detector}: {{}}}}"
        lines.append(line)
        if line.startswith("      retry:"):
            lines.extend(extra)
    return "\n".join(lines) + "\n"


def one_trial(task: tuple[str, str, int, float]) -> dict[str, Any]:
    """(name, mission text, seed, map error) → the trial's first attempt cause, all attempts' causes, result."""
    name, text, seed, offset_m = task
    loaded = load_mission_text(text, f"<{name}>")
    if offset_m:
        loaded = apply_parameter(loaded, "as_built_offset_m", offset_m)
    result = execute(loaded, backend_name="sim", seed=seed, record=False)
    traverses = (result.ground_truth or {}).get("traverses") or []
    steps = [s for s in result.summary["steps"] if s["kind"] == "tbranch"]
    attempts = int(steps[0]["attempts"]) if steps else 0
    causes = [str(t["reason"]) for t in traverses]
    # attempts the simulator decided nothing for: the detector never triggered (missed) or the run ended
    causes += ["missed"] * max(0, attempts - len(causes))
    return {"completed": result.summary["result"] == "completed", "causes": causes[: max(attempts, 1)],
            "sim_time_s": float(result.summary.get("sim_time_s") or 0.0)}


def summarise(trials: list[dict[str, Any]]) -> dict[str, Any]:
    n = len(trials)
    first = Counter(t["causes"][0] if t["causes"] else "none" for t in trials)
    every = Counter(c for t in trials for c in t["causes"])
    approaches = sum(len(t["causes"]) for t in trials)
    ok = first.get("passed", 0)
    done = sum(t["completed"] for t in trials)
    return {
        "trials": n,
        "first_attempt": {"rate": round(ok / n, 4), "ci95": [round(x, 4) for x in wilson_interval(ok, n)],
                          "by_cause": dict(first)},
        "attempts": dict(every),
        "approaches": approaches,
        "late_per_attempt": round(every.get("late", 0) / approaches, 4) if approaches else None,
        "false_triggers_per_approach": round(every.get("false_trigger", 0) / approaches, 4) if approaches else None,
        "false_triggers_per_approach_ci95": [round(x, 4) for x in wilson_interval(every.get("false_trigger", 0),
                                                                                   approaches)],
        "mission_success": {"rate": round(done / n, 4), "ci95": [round(x, 4) for x in wilson_interval(done, n)]},
        "mean_sim_time_s": round(sum(t["sim_time_s"] for t in trials) / n, 2),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--courses", default="DH")
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--window-m", type=float, default=0.1)
    ap.add_argument("--approach-speed", type=float, default=0.025, help="m/s; 0 = no approach speed")
    ap.add_argument("--budget", type=float, default=0.01, help="false triggers per approach; 0 = the mission's threshold")
    ap.add_argument("--detector", default=None, help="replace the mission's detector (its defaults)")
    ap.add_argument("--baseline", action="store_true", help="also run the course missions unchanged")
    ap.add_argument("--as-is", nargs="*", default=[], metavar="FILE", help="mission files run as they are")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--map-offsets", type=float, nargs="*", default=[0.0], metavar="M",
                    help="as-built error of the tee against the map [m], one run per value")
    args = ap.parse_args(argv)
    started = time.perf_counter()
    configs: list[tuple[str, str]] = []
    for c in args.courses:
        configs.append((f"{c}-map-aware", map_aware_text(c, args.window_m, args.approach_speed or None,
                                                         args.budget or None, args.detector)))
        if args.baseline:
            configs.append((c, (MISSIONS / f"course-{c}.yaml").read_text(encoding="utf-8")))
    for f in args.as_is:
        configs.append((Path(f).stem, Path(f).read_text(encoding="utf-8")))
    if len(args.map_offsets) > 1 or args.map_offsets != [0.0]:
        runs = [(f"{name}@{off:+g}", text, off) for name, text in configs for off in args.map_offsets]
    else:
        runs = [(name, text, 0.0) for name, text in configs]
    tasks = [(name, text, args.seed + i, off) for name, text, off in runs for i in range(args.trials)]
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        results = list(pool.map(one_trial, tasks, chunksize=8))
    doc: dict[str, Any] = {"setup": {k: v for k, v in vars(args).items()}, "missions": {}}
    for j, (name, _, _) in enumerate(runs):
        doc["missions"][name] = summarise(results[j * args.trials:(j + 1) * args.trials])
    doc["wall_s"] = round(time.perf_counter() - started, 1)
    json.dump(doc, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
