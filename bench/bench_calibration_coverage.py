"""How often do calibrate's intervals cover a hidden robot's truth? Seed triples of calibration runs.

Records 3·``--triples`` dry-runs (seeds 0, 1, 2, ...) of missions/calibration.yaml
for the hidden robot of tests/test_calibration.py (σ(ψ2) 0.35°, σ(ψ1) 0.30°,
K +10%, Θnat 104°), calibrates each consecutive triple and prints one JSON
document: per parameter the relative errors, their range, how many
estimates lie within ±10% and how many 95% intervals cover the truth
(docs/calibration.md, "Checked on runs whose truth is known").

    nice python bench/bench_calibration_coverage.py [--triples 30]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from bench_calibration_campaign import HIDDEN

from airo_mission.calibration.estimate import calibrate_runs
from airo_mission.cli import main as cli

REPO = Path(__file__).resolve().parent.parent
MISSION = REPO / "missions" / "calibration.yaml"
TRUTH = {"psi2_sigma_deg": 0.35, "psi1_sigma_deg": 0.30, "spring_stiffness_nm_per_deg": 0.01276,
         "spring_natural_angle_deg": 104.0}


def run(triples: int) -> dict[str, Any]:
    started = time.perf_counter()
    errors: dict[str, list[float | None]] = {k: [] for k in TRUTH}
    covered = dict.fromkeys(TRUTH, 0)
    calibrate_s = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp)
        robot = base / "hidden.yaml"
        robot.write_text(HIDDEN)
        for i in range(triples):
            runs = []
            for seed in range(3 * i, 3 * i + 3):
                out = base / f"run{seed}"
                with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
                    cli(["dry-run", str(MISSION), "--robot", str(robot), "--seed", str(seed), "--out", str(out), "--quiet"])
                runs.append(out)
            t0 = time.perf_counter()
            doc = calibrate_runs(list(runs))
            calibrate_s += time.perf_counter() - t0
            for name, truth in TRUTH.items():
                est = doc["written"].get(name)
                if est is None:
                    errors[name].append(None)
                    continue
                errors[name].append(round(100.0 * (est["value"] / truth - 1.0), 2))
                covered[name] += est["ci95"][0] <= truth <= est["ci95"][1]
    summary = {}
    for name, errs in errors.items():
        got = [e for e in errs if e is not None]
        summary[name] = {"truth": TRUTH[name], "error_pct": errs, "min_pct": min(got, default=None),
                         "max_pct": max(got, default=None), "within_10pct": sum(abs(e) <= 10.0 for e in got),
                         "not_written": errs.count(None), "interval_covers": covered[name]}
    return {"benchmark": "calibration_coverage", "triples": triples, "parameters": summary,
            "mean_calibrate_s": round(calibrate_s / max(triples, 1), 3),
            "wall_s": round(time.perf_counter() - started, 1), "python": sys.version.split()[0]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--triples", type=int, default=30)
    args = parser.parse_args(argv)
    print(json.dumps(run(args.triples), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
