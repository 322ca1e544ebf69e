"""Soak benchmark: resident memory across one simulated hour of missions run back to back.

The course missions (``missions/course-*.yaml``) are run through
``execute()`` one after another, alternating ``record=True`` (a run
directory in a temporary folder, deleted after each run) and
``record=False`` (everything in memory, as campaigns do), with a new seed
each time, until the simulated time adds up to ``--sim-hours``. Resident
memory (VmRSS from /proc/self/status, else ``resource``' peak) is sampled
after a warm-up round (imports, caches, first allocations) and at the end;
growth above 10 % would point at a leak (recorders, backends, state machines
or the CAN-free registries kept alive between runs).

Prints one JSON document: ``rss_start_mb``, ``rss_end_mb``, ``growth_pct``,
``target_growth_pct`` (10), ``ok``, ``runs``, ``sim_hours``, ``wall_s``,
``sim_s_per_wall_s``, ``rss_samples_mb`` (every ~10 % of the soak).

Usage: ``python bench/soak.py [--sim-hours H]`` (default 1.0).
"""

from __future__ import annotations

import argparse
import gc
import json
import resource
import shutil
import tempfile
import time
from pathlib import Path

from airo_mission.engine.session import execute
from airo_mission.mission.loader import LoadedMission, load_mission

ROOT = Path(__file__).resolve().parent.parent
TARGET_GROWTH_PCT = 10.0


def rss_mb() -> float:
    """Current resident set size [MiB] (VmRSS); the peak from ``resource`` where /proc is absent."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def missions() -> list[LoadedMission]:
    return [load_mission(p) for p in sorted((ROOT / "missions").glob("course-*.yaml"))]


def run_once(loaded: LoadedMission, seed: int, record: bool, tmp: Path) -> float:
    """One mission run; returns its simulated time [s]."""
    out = tmp / f"run-{seed}" if record else None
    result = execute(loaded, seed=seed, record=record, out_dir=out)
    if out is not None:
        shutil.rmtree(out, ignore_errors=True)
    return float(result.summary["sim_time_s"])


def soak(sim_hours: float) -> dict[str, object]:
    loaded = missions()
    with tempfile.TemporaryDirectory(prefix="airo-soak-") as tmp_name:
        tmp = Path(tmp_name)
        seed = 0
        for m in loaded:  # warm-up: every mission once, both ways
            run_once(m, seed, True, tmp)
            run_once(m, seed, False, tmp)
            seed += 1
        gc.collect()
        start_mb = rss_mb()
        target_s = sim_hours * 3600.0
        sim_s = 0.0
        runs = 0
        samples = [round(start_mb, 2)]
        next_sample = target_s / 10
        t0 = time.perf_counter()
        while sim_s < target_s:
            m = loaded[runs % len(loaded)]
            sim_s += run_once(m, seed, record=runs % 2 == 0, tmp=tmp)
            seed += 1
            runs += 1
            if sim_s >= next_sample:
                samples.append(round(rss_mb(), 2))
                next_sample += target_s / 10
        wall_s = time.perf_counter() - t0
        gc.collect()
        end_mb = rss_mb()
    growth = 100.0 * (end_mb - start_mb) / start_mb
    return {
        "benchmark": "soak",
        "sim_hours": round(sim_s / 3600.0, 3),
        "runs": runs,
        "missions": [m.mission.name for m in loaded],
        "rss_start_mb": round(start_mb, 2),
        "rss_end_mb": round(end_mb, 2),
        "growth_pct": round(growth, 2),
        "target_growth_pct": TARGET_GROWTH_PCT,
        "ok": growth < TARGET_GROWTH_PCT,
        "wall_s": round(wall_s, 2),
        "sim_s_per_wall_s": round(sim_s / wall_s, 1) if wall_s > 0 else None,
        "rss_samples_mb": samples,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-hours", type=float, default=1.0, help="simulated hours to run (default 1)")
    args = parser.parse_args()
    if args.sim_hours <= 0:
        parser.error("--sim-hours must be positive")
    print(json.dumps(soak(args.sim_hours), indent=2))


if __name__ == "__main__":
    main()
