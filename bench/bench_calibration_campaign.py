"""Does the calibrated robot file predict a hidden robot's campaign rates on all ten courses?

Issue 18's check: "A 200-trial campaign with the calibrated robot file
predicts the hidden robot's per-course first-attempt rates within their 95%
intervals where the default robot file does not." Steps:

1. three dry-runs (seeds 0-2) of missions/calibration.yaml for a hidden
   robot (σ(ψ2) 0.35°, σ(ψ1) 0.30°, K +10%, Θnat 104° instead of 112°;
   ``--hidden`` for another robot file), then ``calibrate`` on them;
2. per course (missions/course-A..J.yaml) campaigns of ``--trials``
   trials: the hidden robot (the truth, ``--seed 1``), and the calibrated
   file and the defaults twice: with ``--seed 0`` (independent draws: the
   issue's check; two campaigns of the *same* robot then land inside each
   other's 95% interval only ~83% of the time, and the courses share their
   approach's noise draws, so one lucky truth seed moves several courses at
   once) and with the truth's seed 1 (common random numbers: the same
   placement, noise and friction draws, so what differs is the robot file),
   and the hidden robot itself with seed 0 (what a perfect file would score);
3. one JSON document: per course the truth's first-attempt rate with its
   Wilson 95% interval, each prediction and whether it lies inside, and the
   false-trigger and traction-failure counts that explain the rates.

``--traction-runs N`` adds N dry-runs of missions/course-C.yaml by the
hidden robot to the calibration (the friction μ needs many traverses,
docs/calibration.md); with ``--hidden`` a robot whose μ differs.

    nice python bench/bench_calibration_campaign.py [--trials 200] [--jobs 2] [--hidden FILE] [--traction-runs 40]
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

from airo_mission.cli import main as cli

REPO = Path(__file__).resolve().parent.parent
MISSION = REPO / "missions" / "calibration.yaml"
COURSES = "ABCDEFGHIJ"
HIDDEN = """\
version: 1
name: hidden
params:
  spring_stiffness_nm_per_deg: 0.01276
  spring_natural_angle_deg: 104.0
noise:
  psi2_sigma_deg: 0.35
  psi1_sigma_deg: 0.30
"""


def _quiet(argv: list[str]) -> tuple[int, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = cli(argv)
    return code, out.getvalue()


def _campaign(course: str, robot: Path | None, seed: int, trials: int, jobs: int) -> dict[str, Any]:
    argv = ["campaign", str(REPO / "missions" / f"course-{course}.yaml"), "--trials", str(trials),
            "--seed", str(seed), "--jobs", str(jobs), "--json"]
    if robot is not None:
        argv += ["--robot", str(robot)]
    code, text = _quiet(argv)
    if code != 0:
        raise SystemExit(f"campaign on course {course} exited {code}")
    m = json.loads(text)["missions"][0]
    return {"rate": m["first_attempt_rate"], "ci95": m["first_attempt_ci"], "false_triggers": m["false_triggers"],
            "traction": m["failures"]["traction"], "late": m["failures"]["late_trigger"]}


def run(trials: int, jobs: int, hidden_text: str, traction_runs: int = 0) -> dict[str, Any]:
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp)
        hidden = base / "hidden.yaml"
        hidden.write_text(hidden_text)
        runs = []
        for seed in (0, 1, 2):
            out = base / f"run{seed}"
            _quiet(["dry-run", str(MISSION), "--robot", str(hidden), "--seed", str(seed), "--out", str(out), "--quiet"])
            runs.append(str(out))
        for seed in range(traction_runs):
            out = base / f"traction{seed}"
            _quiet(["dry-run", str(REPO / "missions" / "course-C.yaml"), "--robot", str(hidden), "--seed", str(seed),
                    "--out", str(out), "--quiet"])
            runs.append(str(out))
        calibrated = base / "calibrated.yaml"
        code, text = _quiet(["calibrate", *runs, "-o", str(calibrated), "--json"])
        if code != 0:
            raise SystemExit(f"calibrate exited {code}")
        written = {k: v["value"] for k, v in json.loads(text)["written"].items()}
        rows = []
        for course in COURSES:
            truth = _campaign(course, hidden, 1, trials, jobs)
            low, high = truth["ci95"]
            row: dict[str, Any] = {"course": course, "truth": truth}
            # the truth itself with the predictions' seed: what a perfect robot file would score
            same = _campaign(course, hidden, 0, trials, jobs)
            row["hidden_seed0"] = {**same, "inside": low <= same["rate"] <= high}
            for key, robot in (("calibrated", calibrated), ("defaults", None)):
                for seed, suffix in ((0, ""), (1, "_common_seed")):
                    got = _campaign(course, robot, seed, trials, jobs)
                    row[key + suffix] = {**got, "inside": low <= got["rate"] <= high}
            rows.append(row)
    return {
        "benchmark": "calibration_campaign",
        "trials": trials,
        "hidden_file": hidden_text,
        "traction_runs": traction_runs,
        "calibrated_file": written,
        "courses": rows,
        "calibrated_inside": sum(r["calibrated"]["inside"] for r in rows),
        "defaults_inside": sum(r["defaults"]["inside"] for r in rows),
        "hidden_seed0_inside": sum(r["hidden_seed0"]["inside"] for r in rows),
        "calibrated_common_seed_inside": sum(r["calibrated_common_seed"]["inside"] for r in rows),
        "defaults_common_seed_inside": sum(r["defaults_common_seed"]["inside"] for r in rows),
        "wall_s": round(time.perf_counter() - started, 1),
        "python": sys.version.split()[0],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--hidden", type=Path, help="the hidden robot's file (default: the one above)")
    parser.add_argument("--traction-runs", type=int, default=0, help="course-C dry-runs added for the friction")
    args = parser.parse_args(argv)
    hidden = args.hidden.read_text() if args.hidden else HIDDEN
    print(json.dumps(run(args.trials, args.jobs, hidden, args.traction_runs), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
