"""Time ``calibrate`` on three 1-minute recorded runs of a robot with hidden parameters.

The runs are dry-runs of missions/calibration.yaml with its inspection stop
lengthened so each lasts about 60 s of robot time, for a hidden robot
(σ(ψ2) 0.35°, σ(ψ1) 0.30°, spring 10% stiffer, natural angle 104° instead
of 112°). Prints one JSON document:
the wall time of the whole calibration (reading the runs, the noise
estimate, the spring fit with one and with both spring parameters free, the robot file) against the
60 s target, the calibration alone without reading, and the recovered
values against the truth. Seeds 0-2.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
import tempfile
import time
from pathlib import Path

from airo_mission.calibration.estimate import calibrate_runs, calibration_robot_file
from airo_mission.cli import main

REPO = Path(__file__).resolve().parent.parent
MISSION = REPO / "missions" / "calibration.yaml"
TARGET_S = 60.0
TRUTH = {"psi2_sigma_deg": 0.35, "psi1_sigma_deg": 0.30, "spring_stiffness_nm_per_deg": 0.0116 * 1.1,
         "spring_natural_angle_deg": 104.0}


def _record(base: Path) -> tuple[list[Path], list[float]]:
    mission = base / "calibration-1min.yaml"
    mission.write_text(MISSION.read_text().replace("dwell_s: 2}", "dwell_s: 12}", 1))  # ~60 s of robot time
    robot = base / "hidden.yaml"
    robot.write_text("version: 1\nparams:\n  spring_stiffness_nm_per_deg: "
                     f"{TRUTH['spring_stiffness_nm_per_deg']!r}\n  spring_natural_angle_deg: "
                     f"{TRUTH['spring_natural_angle_deg']!r}\nnoise:\n  psi2_sigma_deg: 0.35\n  psi1_sigma_deg: 0.3\n")
    runs, lengths = [], []
    for seed in (0, 1, 2):
        out = base / f"run{seed}"
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            main(["dry-run", str(mission), "--robot", str(robot), "--seed", str(seed), "--out", str(out), "--quiet"])
        runs.append(out)
        lengths.append(json.loads((out / "summary.json").read_text())["sim_time_s"])
    return runs, lengths


def main_bench() -> dict[str, object]:
    with tempfile.TemporaryDirectory() as tmp:
        runs, lengths = _record(Path(tmp))
        t0 = time.perf_counter()
        doc = calibrate_runs(list(runs))
        calibration_robot_file(doc, "bench")
        wall = time.perf_counter() - t0
    recovered = {name: {"truth": truth, "value": doc["written"][name]["value"],
                        "ci95": doc["written"][name]["ci95"],
                        "error_pct": round(100.0 * (doc["written"][name]["value"] / truth - 1.0), 2)}
                 if name in doc["written"] else {"truth": truth, "written": False}
                 for name, truth in TRUTH.items()}
    return {
        "benchmark": "calibrate",
        "runs": len(runs),
        "run_sim_s": lengths,
        "calibrate_wall_s": round(wall, 3),
        "target_s": TARGET_S,
        "meets_target": wall < TARGET_S,
        "recovered": recovered,
        "python": sys.version.split()[0],
    }


if __name__ == "__main__":
    print(json.dumps(main_bench(), indent=2))
