"""Table III predicted as a band over the profile's declared unknowns; prints one JSON document.

For the derived default profile (robot/provenance.py) this runs the ten
course missions and reports, per course, the first-attempt rate with its
Wilson 95 % interval and the first attempts' failure modes, and overall the
negative-binomial log-likelihood of Table III (campaign/paper.py) against
the baselines:

* ``centre``: every unknown at its default, ``--trials`` trials a course for
  each of ``--seeds`` (pooled; each seed's own log-likelihood listed too);
* ``band``: one unknown at a time moved to default × (1 ± ``--step``)
  (``--band pm``, default ±10 %) or to the ends of its declared range
  (``--band range``), ``--trials`` trials a course on the first seed, on
  ``--band-courses`` (the other courses keep the centre's rates for the
  log-likelihood, said in the output).

Usage: ``python bench/bench_fidelity.py [--trials 200] [--seeds 0 1 2] [--jobs 1]
[--band pm|range|none] [--band-courses BCDEH] [--only NAME ...] [--robot airo-5.2-swept] [--png FILE] [--from-json FILE]``

``--png`` plots, per course, Table III's rate with its Wilson interval, the
centre's first-attempt rate with its interval and the band (lowest to highest
rate over the band's points); ``--from-json`` re-plots a document this bench
printed, without running anything.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from airo_mission.campaign.paper import (
    TABLE_III,
    baselines,
    compare_with_table_iii,
    profile_values,
)
from airo_mission.campaign.paper_runs import course_results, default_missions
from airo_mission.campaign.stats import wilson_interval
from airo_mission.errors import AiroMissionError
from airo_mission.robot.params import RobotParams, robot_profile
from airo_mission.robot.provenance import COURSE_INPUT_DEFAULTS, unknowns

SWEPT_COURSE_INPUTS = ("approach_speed_mps",)
"""Course inputs the band sweeps (``j_wall_in_front`` is a property of the route; docs/simulator.md)."""
NOT_SWEPT = ("middle_joint_min_deg", "middle_joint_max_deg")
"""Unknowns no course reaches (the joint's mechanical stops, beyond the trajectory's −20°…50°)."""
INERT_IN_MODEL = {
    False: ("sphere_edge_indentation_m",),
    True: ("turn_window_diameter_fraction", "release_travel_sphere_fraction"),
}
"""Unknowns the profile's turn model does not read (``swept_turn_model`` false / true; docs/simulator.md)."""


def _default(name: str) -> float:
    if name in COURSE_INPUT_DEFAULTS:
        return COURSE_INPUT_DEFAULTS[name]
    return float(RobotParams.model_fields[name].default)


def band_points(
    kind: str, step: float, only: Sequence[str] = (), swept: bool = False
) -> list[tuple[str, dict[str, float]]]:
    """One unknown at a time at its two ends (``swept``: the profile's turn model, whose inert unknowns are left out)."""
    names = [n for n in unknowns() if (n in RobotParams.model_fields or n in SWEPT_COURSE_INPUTS)
             and n not in NOT_SWEPT and n not in INERT_IN_MODEL[swept]]
    names = [n for n in names if not only or n in only]
    points = []
    for name in names:
        prov = unknowns()[name]
        if kind == "range":
            ends = [prov.low, prov.high]
        else:
            ends = [_default(name) * (1 - step), _default(name) * (1 + step)]
        for value in ends:
            assert value is not None
            points.append((f"{name}={value:g}", {name: float(value)}))
    return points


def _courses(results: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    out = {}
    for c, r in results.items():
        k, n = TABLE_III[c]
        lo, hi = wilson_interval(k, n)
        rate = r["passed"] / r["n"]
        out[c] = {
            "rate": rate, "ci": list(wilson_interval(r["passed"], r["n"])), "n": r["n"],
            "inside_paper_ci": lo <= rate <= hi, "modes": {m: v for m, v in r["modes"].items() if v},
        }
    return out


def _pool(parts: Sequence[Mapping[str, Mapping[str, Any]]]) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for part in parts:
        for c, r in part.items():
            o = out.setdefault(c, {"passed": 0, "n": 0, "modes": {}})
            o["passed"] += r["passed"]
            o["n"] += r["n"]
            for m, v in r["modes"].items():
                o["modes"][m] = o["modes"].get(m, 0) + v
    return out


def _commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=10,
                             cwd=Path(__file__).resolve().parent)
        return out.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""


def band_of(doc: Mapping[str, Any], course: str) -> tuple[float, float] | None:
    """Lowest and highest first-attempt rate of ``course`` over the band's points (None: not run there)."""
    rates = [b["courses"][course]["rate"] for b in doc.get("band", []) if course in b["courses"]]
    return (min(rates), max(rates)) if rates else None


def plot(doc: Mapping[str, Any], path: str) -> None:
    """Table III, the centre and the band per course, in one figure (matplotlib imported here only)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    courses = sorted(TABLE_III)
    fig, ax = plt.subplots(figsize=(8.0, 3.6))
    for i, c in enumerate(courses):
        k, n = TABLE_III[c]
        lo, hi = wilson_interval(k, n)
        ax.errorbar(i - 0.15, k / n, yerr=[[k / n - lo], [hi - k / n]], fmt="ks", capsize=3,
                    label="Table III (Wilson 95 %)" if i == 0 else None)
        centre = doc["centre"]["courses"][c]
        r, (clo, chi) = centre["rate"], centre["ci"]
        ax.errorbar(i + 0.15, r, yerr=[[r - clo], [chi - r]], fmt="o", color="tab:blue", capsize=3,
                    label=f"simulator, {centre['n']} first attempts" if i == 0 else None)
        band = band_of(doc, c)
        if band is not None:
            ax.fill_between([i + 0.02, i + 0.28], band[0], band[1], color="tab:blue", alpha=0.25,
                            label="band over the unknowns" if c == "B" else None)
    ax.set_xticks(range(len(courses)), courses)
    ax.set_ylim(0.0, 1.05)
    ax.set_ylabel("success per attempt")
    ax.set_title(f"Table III vs {doc.get('robot', 'airo-5.2')} ({doc.get('commit') or 'working tree'}): log L "
                 f"{doc['centre']['log_likelihood']:.2f} (constant {doc['baselines']['constant']:.2f})", fontsize=9)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=200)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--band", choices=("pm", "range", "none"), default="pm")
    p.add_argument("--step", type=float, default=0.10, help="relative step of --band pm")
    p.add_argument("--band-courses", default="ABCDEFGHIJ", help="courses run at each band point")
    p.add_argument("--only", nargs="*", default=[], help="sweep only these unknowns")
    p.add_argument("--robot", default="airo-5.2", help="built-in profile (airo-5.2-swept: the swept turn model)")
    p.add_argument("--png", help="plot Table III, the centre and the band here")
    p.add_argument("--from-json", help="plot this bench's earlier JSON document instead of running")
    args = p.parse_args(argv)
    if args.from_json:
        if not args.png:
            print("error: --from-json needs --png", file=sys.stderr)
            return 2
        try:
            plot(json.loads(Path(args.from_json).read_text(encoding="utf-8")), args.png)
        except (OSError, ValueError, KeyError) as exc:
            print(f"error: {args.from_json}: {exc}", file=sys.stderr)
            return 2
        return 0
    if args.trials <= 0 or args.jobs <= 0:
        print("error: --trials and --jobs must be positive", file=sys.stderr)
        return 2
    try:
        base = profile_values(args.robot)
    except AiroMissionError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    files = default_missions()
    t0 = time.perf_counter()
    per_seed = [course_results(files, trials=args.trials, seeds=[s], jobs=args.jobs, values=base or None)
                for s in args.seeds]
    centre = _pool(per_seed)
    centre_cmp = compare_with_table_iii(centre)
    doc: dict[str, Any] = {
        "commit": _commit(),
        "robot": args.robot,
        "trials_per_course_and_seed": args.trials,
        "seeds": args.seeds,
        "baselines": baselines(),
        "centre": {
            "courses": _courses(centre),
            "log_likelihood": centre_cmp["log_likelihood"],
            "log_likelihood_per_seed": [compare_with_table_iii(r)["log_likelihood"] for r in per_seed],
            "inside_paper_ci": centre_cmp["inside_paper_ci"],
        },
        "band": [],
    }
    band_files = [f for f in files if Path(f).stem[-1].upper() in args.band_courses.upper()]
    if args.band != "none":
        swept = robot_profile(args.robot).swept_turn_model
        for label, values in band_points(args.band, args.step, args.only, swept):
            res = course_results(band_files, trials=args.trials, seeds=args.seeds[:1], jobs=args.jobs,
                                 values={**base, **values})
            merged = {**centre, **res}
            cmp = compare_with_table_iii(merged)
            doc["band"].append({
                "point": label,
                "courses": _courses(res),
                "log_likelihood": cmp["log_likelihood"],
                "courses_from_centre": sorted(set(centre) - set(res)),
                "d_inside": _courses(res).get("D", {}).get("inside_paper_ci"),
                "h_inside": _courses(res).get("H", {}).get("inside_paper_ci"),
            })
    lls = [b["log_likelihood"] for b in doc["band"]]
    doc["band_min_log_likelihood"] = min(lls) if lls else None
    doc["band_max_log_likelihood"] = max(lls) if lls else None
    doc["wall_time_s"] = round(time.perf_counter() - t0, 1)
    print(json.dumps(doc, indent=1, default=float))
    if args.png:
        plot(doc, args.png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
