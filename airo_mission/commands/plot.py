"""``airo-mission plot RUN_DIR [-o FILE] [--x time|distance]``: a Fig. 13-style PNG of a run.

Panels: θ3in and θ3; τ3d, τ3 and filtered τ3; Δψ2 with its threshold, failed
attempts shaded with their cause; every state labelled. ``--x distance``
puts odometry (chainage) on the x axis. Default output ``RUN_DIR/plot.png``;
``-o`` must name a ``.png`` file, which is written atomically. Exit 0, or 2
when the run directory cannot be read, a run is still writing it, or the
output cannot be written (or is a recorded file of the run, unless
``--overwrite-run-file``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from airo_mission.telemetry.plot import X_AXES, plot_run
from airo_mission.telemetry.record import open_run, output_path

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "plot",
        help="plot a run directory like the paper's Fig. 13 (PNG)",
        description="Plot θ3in/θ3, τ3d/τ3/filtered τ3, Δψ2 with its threshold and the state timeline.",
    )
    p.add_argument("run_dir", metavar="RUN_DIR", type=Path, help="a run directory (from dry-run or run)")
    p.add_argument("-o", "--output", type=Path, metavar="FILE", help="PNG to write (default RUN_DIR/plot.png)")
    p.add_argument("--x", dest="x_axis", choices=sorted(X_AXES), default="time",
                   help="x axis: time [s] (default) or distance along the pipe [m]")
    p.add_argument("--overwrite-run-file", action="store_true",
                   help="allow -o to replace a recorded file of the run (refused otherwise)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    open_run(args.run_dir, what="plot")  # a live run: exit 2, nothing written
    if args.output is not None:
        output_path(args.output, args.run_dir, overwrite_run_file=args.overwrite_run_file)
    out = plot_run(args.run_dir, args.output, args.x_axis)
    print(f"wrote {out}", file=sys.stderr)
    return 0
