"""``airo-mission export-log RUN_DIR --format candump|mcap [-o FILE]``: a run's record in another format.

``candump``: the run's lossless BLF log written out in candump ``-L`` format
(stdout by default), which ``cantools decode`` and the can-utils read.
``mcap``: ``run.mcap`` (or ``-o FILE``) rebuilt from ``telemetry.csv`` and
``events.jsonl``, for runs recorded before the live MCAP writer (or resumed
ones, whose live MCAP is split in two files). ``-o`` is never a recorded file of
the run (``frames.blf``, ``telemetry.csv``, ``events.jsonl``, its ``run.mcap``...)
unless ``--overwrite-run-file`` is given; the default ``RUN_DIR/run.mcap`` is
written only where the run has none.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from airo_mission.backends.can.framelog import export_candump
from airo_mission.output_files import atomic_output
from airo_mission.telemetry.record import open_run, output_path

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
    p.add_argument("--overwrite-run-file", action="store_true",
                   help="allow -o to replace a recorded file of the run, such as its run.mcap (refused otherwise)")
    p.set_defaults(func=run)


def _source_dir(run_dir: str) -> Path:
    """The run directory being read (a frame log file given directly: its folder)."""
    p = Path(run_dir)
    return p if p.is_dir() else p.parent


def run(args: argparse.Namespace) -> int:
    if Path(args.run_dir).is_dir():
        open_run(Path(args.run_dir), what="export-log")  # a run still writing its log: exit 2
    if args.output is not None:
        output_path(args.output, _source_dir(args.run_dir), overwrite_run_file=args.overwrite_run_file)
    if args.format == "mcap":
        from airo_mission.telemetry.recorded import export_mcap, read_run

        out = args.output
        if out is None:  # the run's own run.mcap only where it has none (a run recorded before the MCAP writer)
            out = Path(args.run_dir) / "run.mcap"
            if out.exists() and not args.overwrite_run_file:
                read_run(Path(args.run_dir))  # a record that cannot be read says so first
                output_path(out, Path(args.run_dir), option="the default output")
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
