"""Validation against the paper's Table III: simulated first-attempt rates per course.

Table III gives, per course, five successes and the attempts they took
(5/11 on course D). This module holds those figures, ranks the simulator's
rates against them (Spearman, ties averaged) and writes the comparison plot.
Run it to regenerate the figures of ``docs/validation.md``:

    python -m airo_mission.campaign.paper --trials 200 [--jobs J] [--png docs/validation.png]
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from airo_mission.campaign.stats import wilson_interval
from airo_mission.output_files import json_text, write_text_atomic

__all__ = ["TABLE_III", "table_iii_rate", "spearman", "compare_with_table_iii", "main"]

#: Table III of the paper: (successes, attempts) per course.
TABLE_III: dict[str, tuple[int, int]] = {
    "A": (5, 5), "B": (5, 6), "C": (5, 6), "D": (5, 11), "E": (5, 6),
    "F": (5, 5), "G": (5, 5), "H": (5, 7), "I": (5, 5), "J": (5, 5),
}


def table_iii_rate(course: str) -> float:
    successes, attempts = TABLE_III[course]
    return successes / attempts


def _ranks(values: Sequence[float]) -> list[float]:
    """Ranks from 1, ties sharing their average rank."""
    order = sorted(range(len(values)), key=lambda i: values[i])
    ranks = [0.0] * len(values)
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and values[order[j + 1]] == values[order[i]]:
            j += 1
        for k in range(i, j + 1):
            ranks[order[k]] = (i + j) / 2 + 1
        i = j + 1
    return ranks


def spearman(x: Sequence[float], y: Sequence[float]) -> float | None:
    """Spearman's rank correlation (Pearson on average ranks); None if either side is constant."""
    if len(x) != len(y) or len(x) < 2:
        raise ValueError("spearman needs two sequences of the same length, at least 2")
    rx, ry = _ranks(x), _ranks(y)
    mx, my = sum(rx) / len(rx), sum(ry) / len(ry)
    sxy = sum((a - mx) * (b - my) for a, b in zip(rx, ry, strict=True))
    sxx = sum((a - mx) ** 2 for a in rx)
    syy = sum((b - my) ** 2 for b in ry)
    if sxx == 0 or syy == 0:
        return None
    return sxy / math.sqrt(sxx * syy)


def _course(name: str) -> str | None:
    letter = name.rsplit("-", 1)[-1].upper()
    return letter if letter in TABLE_III else None


def compare_with_table_iii(doc: Mapping[str, Any]) -> dict[str, Any]:
    """Per course: Table III's rate with its Wilson interval next to the simulated one."""
    rows = []
    for m in doc["missions"]:
        course = _course(m["name"])
        if course is None:
            continue
        k, n = TABLE_III[course]
        rows.append(
            {
                "course": course,
                "paper": f"{k}/{n}",
                "paper_rate": k / n,
                "paper_ci": list(wilson_interval(k, n)),
                "sim_first_attempt_rate": m["first_attempt_rate"],
                "sim_first_attempt_ci": m["first_attempt_ci"],
                "sim_per_attempt_rate": m.get("per_attempt_rate"),
                "sim_mission_success_rate": m["mission_success_rate"],
                "sim_mean_attempts": m["mean_attempts"],
                "latency_median_s": m["latency_s"]["median"],
                "false_triggers": m["false_triggers"],
                "missed": m["missed"],
                "traverse_failures": m["traverse_failures"],
            }
        )
    sim = [r["sim_first_attempt_rate"] or 0.0 for r in rows]
    paper = [r["paper_rate"] for r in rows]
    rho = spearman(paper, sim) if len(rows) >= 2 else None
    d_rate = next((r["sim_first_attempt_rate"] or 0.0 for r in rows if r["course"] == "D"), None)
    # Strict: at most one other course at or below D (a tie at 0% does not count as "lowest").
    d_low = d_rate is not None and sum(
        1 for r in rows if r["course"] != "D" and (r["sim_first_attempt_rate"] or 0.0) <= d_rate
    ) <= 1
    wall = [r for r in rows if r["course"] in "AFGI"]  # wall in front per docs/courses.md
    return {
        "rows": rows,
        "spearman": rho,
        "d_among_two_lowest": d_low,
        "wall_in_front_min_rate": min((r["sim_first_attempt_rate"] or 0.0 for r in wall), default=None),
    }


def _markdown(cmp: Mapping[str, Any]) -> str:
    def pct(x: float | None) -> str:
        return "–" if x is None else f"{100 * x:.0f}%"

    def ci(c: Sequence[float] | None) -> str:
        return "–" if not c else f"{100 * c[0]:.0f}–{100 * c[1]:.0f}%"

    lines = [
        "| course | Table III | paper rate (95% CI) | sim first attempt (95% CI) | sim per attempt | sim mission | mean attempts | latency median | false | missed | traverse failures |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in cmp["rows"]:
        lat = r["latency_median_s"]
        lines.append(
            f"| {r['course']} | {r['paper']} | {pct(r['paper_rate'])} ({ci(r['paper_ci'])}) | "
            f"{pct(r['sim_first_attempt_rate'])} ({ci(r['sim_first_attempt_ci'])}) | "
            f"{pct(r['sim_per_attempt_rate'])} | {pct(r['sim_mission_success_rate'])} | "
            f"{r['sim_mean_attempts']:.2f} | {'–' if lat is None else f'{1000 * lat:.0f} ms'} | "
            f"{r['false_triggers']} | {r['missed']} | {r['traverse_failures']} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from airo_mission.campaign.campaign import run_campaign
    from airo_mission.campaign.executors import make_executor
    from airo_mission.campaign.report import plot_campaign
    from airo_mission.mission.loader import load_mission

    parser = argparse.ArgumentParser(description="Simulated first-attempt rates vs Table III")
    parser.add_argument("files", nargs="*", help="course missions (default missions/course-*.yaml)")
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=None)
    parser.add_argument("--png", help="write the comparison plot here")
    parser.add_argument("--json", help="write the campaign document and comparison here")
    args = parser.parse_args(argv)
    repo = Path(__file__).resolve().parents[2]
    files = args.files or sorted(str(p) for p in (repo / "missions").glob("course-*.yaml"))
    missions = [load_mission(f) for f in files]
    with make_executor(args.jobs) as ex:
        doc = run_campaign(missions, trials=args.trials, seed=args.seed, executor=ex, progress=sys.stderr.isatty())
    cmp = compare_with_table_iii(doc)
    if args.png:
        reference = {
            f"course-{c}": (table_iii_rate(c), *wilson_interval(*TABLE_III[c])) for c in TABLE_III
        }
        plot_campaign(
            doc, args.png, reference=reference, reference_label="paper, Table III, per attempt (95% Wilson)"
        )
    if args.json:
        write_text_atomic(args.json, json_text({"campaign": doc, "comparison": cmp}) + "\n")
    print(_markdown(cmp))
    rho = "undefined" if cmp["spearman"] is None else f"{cmp['spearman']:.2f}"
    print(
        f"\nSpearman rank correlation with Table III: {rho}; "
        f"D among the two lowest: {cmp['d_among_two_lowest']}; "
        f"lowest wall-in-front rate: {cmp['wall_in_front_min_rate']}"
    )
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
