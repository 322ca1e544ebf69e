"""``airo-mission replay LOG --mission FILE [--detector NAME[:k=v,...]] [--json]``: a CAN log, offline.

Feeds the logged robot→host frames of a CAN run (its run directory or its
``frames.blf``) through the engine's detection and state logic as fast as the
CPU allows (:mod:`airo_mission.backends.replay`) and reports the same summary
fields as a run. ``--detector`` tries another detector or threshold on the
recorded data, e.g. ``--detector moving_average:threshold_deg=0.8,min_samples=10``
(it replaces every T-branch step's detector). Exit codes as ``run``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from airo_mission.backends.replay.backend import ReplayBackend
from airo_mission.commands.dry_run import add_detector_argument, load_or_report, print_result
from airo_mission.engine.session import execute
from airo_mission.engine.signals import StopRequest, stop_on_signals
from airo_mission.errors import ConfigError
from airo_mission.exit_codes import ExitCode
from airo_mission.values import parse_detector

__all__ = ["register", "run", "parse_detector"]

EXIT_INVALID = ExitCode.INVALID


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "replay",
        help="replay a CAN run's frame log through the engine offline",
        description=(
            "Replay the sensor frames of a CAN run (RUN_DIR or its frames.blf) through the mission's "
            "state machine and detectors, optionally with another detector. Exit 0 completed, "
            "1 aborted, 2 invalid input, 3 fault."
        ),
    )
    p.add_argument("log", metavar="LOG", help="run directory of a CAN run, or its frames.blf")
    p.add_argument("--mission", required=True, metavar="FILE", help="the mission file the run used")
    add_detector_argument(p)
    p.add_argument("--out", type=Path, metavar="DIR", help="write a run directory for the replay")
    p.add_argument("--json", action="store_true", help="print only the summary document on stdout")
    p.set_defaults(func=run)


def check_one_segment(log: str | Path) -> None:
    """ConfigError for the later segments of a resumed run: they start at a checkpoint, not at step 0.

    ``run --resume`` keeps each earlier segment's frame log beside the run
    (``frames.part1.blf``, ...; ``frames.blf`` is the last one). Only the
    first segment starts where the mission starts, so only it replays from
    step 0; a later one would be judged from the wrong step and report a
    false abort.
    """
    path = Path(log)
    run_dir = path if path.is_dir() else path.parent
    parts = sorted(run_dir.glob("frames.part*.blf"), key=lambda p: (len(p.name), p.name))
    if not parts or (path.is_file() and path.name == parts[0].name):
        return
    raise ConfigError(
        f"replay {log}: this run was resumed, and its frame log is in {len(parts) + 1} segments "
        f"({', '.join(p.name for p in parts)}, frames.blf); only the first starts at step 0: replay "
        f"{run_dir / parts[0].name}"
    )


def run(args: argparse.Namespace) -> int:
    check_one_segment(args.log)
    loaded = load_or_report(args.mission)
    if loaded is None:
        return EXIT_INVALID
    detector = parse_detector(args.detector) if args.detector is not None else None
    backend = ReplayBackend(args.log, sensor_timeout_s=loaded.mission.safety.sensor_timeout_s)
    backend.load()  # a log that cannot be replayed: one line, exit 2, before any run (or run directory)
    for gap in backend.gaps:  # holes in the log, replayed on its clock (backends/replay): said, never hidden
        print(f"airo-mission replay: {gap.describe()}", file=sys.stderr)
    stop = StopRequest()
    with stop_on_signals(stop):
        result = execute(
            loaded,
            backend=backend,
            backend_label="replay",  # the record says frames were played back (the report marks it), not "can"
            out_dir=args.out,
            record=args.out is not None,
            detector_override=detector,
            stop=stop,
        )
    print_result(result, args.json)
    return result.exit_code
