"""Engine tick overhead before and after a change, measured in one run: ratios, not absolute times.

Runs ``bench/bench_engine.py`` of a base checkout (its own interpreter, e.g.
a venv where that checkout is installed with ``pip install -e``) and of this
checkout, alternately, ``--rounds`` times each, and prints one JSON document
with both medians and the ratios this/base (below 1: faster now). This
checkout also runs with ``--mcap none`` (run.mcap not written: the engine
core alone, as the base had no MCAP file) so that the two costs are apart. Alternating
in one run is what makes the ratio honest on a shared, noisy machine. ``dry_run_wall_ms`` is
one whole dry-run's wall time (simulated time / speed), with both runs' simulated time beside
it: a simulator change can make the same mission take another simulated time.

Usage::

    git worktree add /tmp/base <commit>
    python3 -m venv /tmp/base-venv && /tmp/base-venv/bin/pip install -e /tmp/base
    python bench/compare_engine.py --base-dir /tmp/base --base-python /tmp/base-venv/bin/python
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
FIGURES = ("tick_overhead_ms.median", "tick_overhead_ms.p99", "tick_total_with_sim_ms_median", "dry_run_sim_s_per_wall_s",
           "dry_run_wall_ms")


def _one(python: str, checkout: Path, repeats: int, *extra: str) -> dict[str, Any]:
    cmd = [python, str(checkout / "bench" / "bench_engine.py"), "--repeats", str(repeats)]
    if checkout == ROOT:
        cmd += ["--steps", "10", "--realtime-ticks", "0", *extra]  # neither figure exists in the base
    out = subprocess.run(cmd, cwd=checkout, capture_output=True, text=True, check=True).stdout
    return json.loads(out)  # type: ignore[no-any-return]


def _get(doc: dict[str, Any], dotted: str) -> float:
    if dotted == "dry_run_wall_ms":
        # derived, so the base's output has it too: the wall time of one whole dry-run. The speed above
        # divides by the run's simulated time, which is not the same for both when the simulator changed
        # (the same mission and seed can take a different time), while a run's fixed costs stay
        return 1e3 * float(doc["dry_run_sim_time_s"]) / float(doc["dry_run_sim_s_per_wall_s"])
    value: Any = doc
    for part in dotted.split("."):
        value = value[part]
    return float(value)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base-dir", type=Path, required=True, help="checkout of the base commit")
    ap.add_argument("--base-python", default=sys.executable, help="interpreter with the base checkout installed")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=3, help="bench_engine.py --repeats per round")
    args = ap.parse_args()
    base_runs, this_runs, bare_runs = [], [], []
    for _ in range(args.rounds):
        base_runs.append(_one(args.base_python, args.base_dir.resolve(), args.repeats))
        this_runs.append(_one(sys.executable, ROOT, args.repeats))
        bare_runs.append(_one(sys.executable, ROOT, args.repeats, "--mcap", "none"))
    doc: dict[str, Any] = {"rounds": args.rounds, "base": str(args.base_dir), "figures": {},
                           "dry_run_sim_time_s": {"base": base_runs[0]["dry_run_sim_time_s"],
                                                  "this": this_runs[0]["dry_run_sim_time_s"]}}
    for name in FIGURES:
        base = statistics.median(_get(d, name) for d in base_runs)
        this = statistics.median(_get(d, name) for d in this_runs)
        bare = statistics.median(_get(d, name) for d in bare_runs)
        doc["figures"][name] = {"base": round(base, 5), "this": round(this, 5), "ratio": round(this / base, 3),
                                "this_without_mcap": round(bare, 5), "ratio_without_mcap": round(bare / base, 3)}
    print(json.dumps(doc, indent=2))


if __name__ == "__main__":
    main()
