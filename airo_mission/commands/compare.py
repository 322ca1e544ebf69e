"""``airo-mission compare RUN_DIR [--robot FILE] [--set NAME=VALUE] [-o FILE] [--json]``: a run beside its prediction.

Dry-runs the run's own mission.yaml (with the robot file or ``--set``
values given) and prints, per step, the recorded and predicted result,
attempts, duration, first detection time and Δψ2, then the residual
statistics of ψ1, ψ2, θ3 and τ3 against distance (first pass), and writes a
plot (default RUN_DIR/compare.png). Exit 0; 2 for a run directory it
cannot use (docs/calibration.md, "Reading compare").
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    from airo_mission.calibration.settings import add_robot_arguments

    p = subparsers.add_parser(
        "compare",
        help="a recorded run beside the simulator's prediction of it (residuals and a plot)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("run_dir", metavar="RUN_DIR", help="recorded run directory")
    p.add_argument("-o", "--output", metavar="FILE", help="plot file (PNG/PDF/SVG; default RUN_DIR/compare.png)")
    p.add_argument("--seed", type=int, help="seed of the prediction (default: the record's seed + 1)")
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    p.add_argument("--overwrite-run-file", action="store_true",
                   help="allow -o to replace a recorded file of the run (refused otherwise)")
    add_robot_arguments(p)
    p.set_defaults(func=run)


def _fmt(value: Any, unit: str = "") -> str:
    if value is None:
        return "-"
    return f"{value:.2f}{unit}" if isinstance(value, float) else f"{value}{unit}"


def run(args: argparse.Namespace) -> int:
    from airo_mission.calibration.compare import compare_run
    from airo_mission.calibration.settings import settings_from_args
    from airo_mission.errors import ConfigError
    from airo_mission.telemetry.record import open_run, output_path

    if args.seed is not None and args.seed < 0:
        raise ConfigError("--seed must not be negative")
    settings = settings_from_args(args.robot, args.robot_sets)
    plot = Path(args.output) if args.output else Path(args.run_dir) / "compare.png"
    open_run(Path(args.run_dir), what="compare")
    output_path(plot, Path(args.run_dir), overwrite_run_file=args.overwrite_run_file)
    doc = compare_run(args.run_dir, settings, seed=args.seed, plot=plot)
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    print(f"{doc['mission']}: recorded {doc['result']['recorded']}, predicted {doc['result']['predicted']} "
          f"({doc['robot']}, prediction seed {doc['prediction_seed']})")
    print(f"{'step':<16} {'result rec/pred':<22} {'attempts':<9} {'duration s':<13} {'detect s':<13} Δψ2 deg")
    for s in doc["steps"]:
        r, p = s["recorded"], s["predicted"]
        print(f"{s['index']:>2} {s['kind']:<13} {r['result'] + '/' + str(p['result']):<22} "
              f"{_fmt(r['attempts'])}/{_fmt(p['attempts']):<7} {_fmt(r['duration_s'])}/{_fmt(p['duration_s']):<7} "
              f"{_fmt(r['first_detection_after_start_s'])}/{_fmt(p['first_detection_after_start_s']):<7} "
              f"{_fmt(r['delta_psi2_deg'])}/{_fmt(p['delta_psi2_deg'])}")
    print("residuals, recorded - predicted, against distance (first pass):")
    for name, st in doc["residuals"].items():
        print(f"  {name:<11} mean {st['mean']:+.3f}  std {st['std']:.3f}  rms {st['rms']:.3f}  "
              f"max {st['max_abs']:.3f}  ({st['points']} points)")
    print(f"plot written to {doc['plot']}")
    return 0
