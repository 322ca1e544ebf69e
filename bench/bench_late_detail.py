"""Why a course's first attempts fail, in the paper's observables; prints one JSON document.

Issue 28 asks whether the simulator's D failures are what the paper says
they were ("the amount of change in potentiometer 2 did not exceed the
threshold value of 1 deg"). For each first attempt of a course mission this
records, from the simulator's ground truth and the run's telemetry:

* the failure mode (campaign/paper_runs.py);
* where the switch to angle control came and where the joint started to bend,
  as travel of the head past the sphere's release (its centre Rr past the
  edge) and past the turn window (negative: inside it);
* the largest eq. (18) Δψ2 the detector saw within 0.2 s of the release (the
  paper's detection horizon) and before the switch.

Usage: ``python bench/bench_late_detail.py [--course D] [--trials 200] [--seeds 0 1 2] [--robot airo-5.2-swept-table3]``
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import statistics
import sys
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from airo_mission.backends.sim.course_geometry import tee_conditions
from airo_mission.campaign.paper import profile_values
from airo_mission.campaign.paper_runs import apply_unknowns, first_attempt_mode, trial_seed
from airo_mission.errors import AiroMissionError
from airo_mission.mission.loader import load_mission
from airo_mission.mission.pipe import PipeTee

ROOT = Path(__file__).resolve().parent.parent
HORIZON_S = 0.2


def _max_stat(rows: Sequence[Mapping[str, str]], t0: float, t1: float) -> float:
    vals = [float(r["delta_psi2_deg"]) for r in rows if t0 <= float(r["t_s"]) < t1]
    vals = [v for v in vals if not math.isnan(v)]
    return max(vals) if vals else float("nan")


def one_trial(loaded: Any, seed: int, release_m: float, window_m: float) -> dict[str, Any]:
    from airo_mission.engine.session import execute

    res = execute(loaded, backend_name="sim", seed=seed, record=False)
    gt = res.ground_truth or {}
    rec: dict[str, Any] = {"mode": first_attempt_mode(res.summary, res.events, gt)}
    losses, traverses = gt.get("contact_losses") or [], gt.get("traverses") or []
    if not losses:
        return rec
    v = abs(loaded.mission.control.speed_mps)
    t_loss = float(losses[0]["t_s"])
    t_release = t_loss + release_m / v
    rows = list(csv.DictReader(io.StringIO("".join(res.telemetry_lines))))
    rec["max_delta_psi2_by_horizon_deg"] = _max_stat(rows, t_loss, t_release + HORIZON_S)
    if traverses:
        tr = traverses[0]
        if tr.get("switch_distance_past_loss_m") is not None:
            rec["switch_past_release_mm"] = (float(tr["switch_distance_past_loss_m"]) - release_m) * 1e3
        if tr.get("turn_distance_past_loss_m") is not None:
            rec["turn_past_window_mm"] = (float(tr["turn_distance_past_loss_m"]) - window_m) * 1e3
    return rec


def _quantiles(xs: Sequence[float]) -> dict[str, float] | None:
    xs = sorted(x for x in xs if not math.isnan(x))
    if not xs:
        return None
    q = statistics.quantiles(xs, n=20) if len(xs) > 1 else [xs[0]] * 19
    return {"n": len(xs), "min": xs[0], "p5": q[0], "median": statistics.median(xs), "p95": q[-1], "max": xs[-1]}


def summarize(recs: Sequence[Mapping[str, Any]], threshold_deg: float) -> dict[str, Any]:
    out: dict[str, Any] = {"n": len(recs), "modes": dict(Counter(r["mode"] for r in recs))}
    for mode in sorted({r["mode"] for r in recs}):
        sub = [r for r in recs if r["mode"] == mode]
        over = [r for r in sub if r.get("max_delta_psi2_by_horizon_deg", float("nan")) > threshold_deg]
        out[mode] = {
            "exceeded_threshold_by_horizon": len(over),
            "max_delta_psi2_by_horizon_deg": _quantiles([r.get("max_delta_psi2_by_horizon_deg", math.nan) for r in sub]),
            "switch_past_release_mm": _quantiles([r.get("switch_past_release_mm", math.nan) for r in sub]),
            "turn_past_window_mm": _quantiles([r.get("turn_past_window_mm", math.nan) for r in sub]),
        }
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--course", default="D")
    p.add_argument("--trials", type=int, default=200)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--robot", default="airo-5.2", help="built-in profile (e.g. airo-5.2-swept-table3)")
    args = p.parse_args(argv)
    if args.trials <= 0 or len(args.course) != 1 or args.course.upper() not in "ABCDEFGHIJ":
        print("error: --trials must be positive and --course one of A-J", file=sys.stderr)
        return 2
    course = args.course.upper()
    try:
        values = profile_values(args.robot)
    except AiroMissionError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    loaded = apply_unknowns(load_mission(ROOT / "missions" / f"course-{course}.yaml"), values)
    tee = next(f for _, f in loaded.pipe.features if isinstance(f, PipeTee))
    cond = tee_conditions(tee, loaded.robot, loaded.pipe.inner_diameter_m)
    recs = [one_trial(loaded, trial_seed(s, course, t), cond.release_travel_m, cond.window_m)
            for s in args.seeds for t in range(args.trials)]
    doc = {"course": course, "robot": args.robot, "trials_per_seed": args.trials, "seeds": args.seeds,
           "release_travel_mm": cond.release_travel_m * 1e3, "window_mm": cond.window_m * 1e3,
           "horizon_s": HORIZON_S, **summarize(recs, 1.0)}
    print(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
