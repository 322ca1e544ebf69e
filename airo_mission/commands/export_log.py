"""``airo-mission export-log RUN_DIR --format candump|mcap [-o FILE]``: a run's record in another format.

``candump``: the run's lossless BLF log written out in candump ``-L`` format
(stdout by default), which ``cantools decode`` and the can-utils read.
``mcap``: ``run.mcap`` (or ``-o FILE``) rebuilt from ``telemetry.csv`` and
``events.jsonl``, for runs recorded before the live MCAP writer (or resumed
ones, whose live MCAP is split in two files).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from airo_mission.backends.can.framelog import export_candump
from airo_mission.output_files import atomic_output

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "export-log",
        help="write a CAN run's frame log as candump text",
        description="Export the frames.blf of a CAN run directory (or a log file) as candump -L text.",
    )
    p.add_argument("run_dir", metavar="RUN_DIR", help="run directory of a CAN run, or a frame log file")
    p.add_argument("--format", choices=["candump", "mcap"], default="candump",
                   help="candump (the CAN frames) or mcap (telemetry, events, state; default file RUN_DIR/run.mcap)")
    p.add_argument("-o", "--output", type=Path, metavar="FILE", help="file to write (default: stdout)")
    p.add_argument("--channel", default="can0", help="channel name written on each line (default can0)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.format == "mcap":
        from airo_mission.telemetry.recorded import export_mcap

        out = args.output or Path(args.run_dir) / "run.mcap"
        n = export_mcap(Path(args.run_dir), out)
        print(f"{n} messages written to {out}", file=sys.stderr)
        return 0
    if args.output is None:
        n = export_candump(args.run_dir, sys.stdout, channel=args.channel)
    else:
        with atomic_output(args.output, encoding="ascii") as out:  # all frames or the old file, never half
            n = export_candump(args.run_dir, out, channel=args.channel)
        print(f"{n} frames written to {args.output}", file=sys.stderr)
    return 0
