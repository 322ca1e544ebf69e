"""``airo-mission calibrate RUN_DIR... -o ROBOT.yaml [--json]``: robot parameters from recorded runs.

Reads each run directory's telemetry, events and mission, estimates what
the runs identify (potentiometer noise and its correlation, the head
spring, the wheel slip; docs/calibration.md), prints each value with its
95% interval and what the runs did not identify, and writes a commented
robot file that ``dry-run --robot``, ``campaign --robot`` and a mission's
``robot:`` accept. Exit 0; 2 for a directory it cannot use.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from airo_mission.errors import ConfigError
from airo_mission.telemetry.record import open_run, output_path

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "calibrate",
        help="estimate robot parameters from recorded runs and write a robot file",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="recorded run directories (dry-run, run)")
    p.add_argument("-o", "--output", required=True, metavar="ROBOT.yaml", help="robot file to write")
    p.add_argument("--name", help="robot name in the file (default: the output file's stem)")
    p.add_argument("--json", action="store_true", help="print the estimates as one JSON document on stdout")
    p.add_argument("--overwrite-run-file", action="store_true",
                   help="allow -o to replace a recorded file of one of the runs (refused otherwise)")
    p.set_defaults(func=run)


def _line(name: str, est: dict[str, Any]) -> str:
    low, high = est["ci95"]
    return f"  {name} = {est['value']:.5g}  (95% {low:.5g} .. {high:.5g}; {est.get('from', '')})"


def run(args: argparse.Namespace) -> int:
    from airo_mission.calibration.estimate import calibrate_runs, calibration_robot_file
    from airo_mission.robot.files import robot_settings_from_text

    out = Path(args.output)
    if out.suffix.lower() not in (".yaml", ".yml"):
        raise ConfigError(f"-o {out}: a robot file ends in .yaml or .yml")
    for run_dir in args.run_dirs:  # a finished run, and never its own pipe.yaml or mission.yaml
        open_run(Path(run_dir), what="calibrate")
        output_path(out, Path(run_dir), overwrite_run_file=args.overwrite_run_file)
    doc = calibrate_runs(args.run_dirs)
    text = calibration_robot_file(doc, args.name or out.stem)
    robot_settings_from_text(text, str(out))  # the file we write is one the loader accepts
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"-o {out}: cannot write ({exc.strerror or exc})") from None
    doc["robot_file"] = str(out)
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    print(f"calibrated from {len(doc['runs'])} run(s); robot file {out}")
    for repeat in doc.get("repeated", []):
        print(f"  counted once: {repeat}")
    print("written:")
    for name, est in doc["written"].items():
        print(_line(name, est))
    print("measured, not written:")
    for name, est in doc["reported"].items():
        if isinstance(est, dict) and "ci95" in est:
            print(_line(name, est))
    print("not identified by these runs:")
    for item in doc["not_identified"]:
        print(f"  {item['name']}: {item['why']}")
    sys.stdout.flush()
    return 0
