"""``airo-mission summarize RUN_DIR [--json]``: rebuild a run's summary.json from its files.

For a run directory whose process was killed before it wrote its summary
(SIGKILL, power loss), or whose summary was lost: the summary is rebuilt
from ``telemetry.csv`` and ``events.jsonl`` (:mod:`airo_mission.telemetry.rebuild`)
and written to ``RUN_DIR/summary.json``. Exit 0; 2 when RUN_DIR is not a run
directory or a run is still writing it (its process holds the directory's
lock, :mod:`airo_mission.telemetry.run_lock`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from airo_mission.bounded_io import check_run_files
from airo_mission.output_files import json_text
from airo_mission.printable import printable
from airo_mission.telemetry.rebuild import write_rebuilt_summary
from airo_mission.telemetry.run_lock import claim_existing

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "summarize",
        help="rebuild summary.json of a run directory from its telemetry and events",
        description=(
            "Rebuild RUN_DIR/summary.json from telemetry.csv and events.jsonl (for a run that was "
            "killed before it wrote its summary). Exit 0; 2 if RUN_DIR is not a run directory."
        ),
    )
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="run directory")
    p.add_argument("--json", action="store_true", help="print only the summary document on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # Held while rebuilding: a live run is refused, and no resume can start meanwhile.
    with claim_existing(args.run_dir, option="summarize"):
        check_run_files(args.run_dir)  # deep, huge or binary content: one line naming file and line
        doc = write_rebuilt_summary(args.run_dir)
    if args.json:
        print(json_text(doc))
        return 0
    print(f"{printable(doc['mission'])}: {doc['result']} ({printable(doc['reason'])})")
    for step in doc["steps"]:
        print(f"  step {step['index']} {step['kind']}: {step['result']}, attempts {step['attempts']}")
    print(f"  {doc['ticks']} ticks, sim time {doc['sim_time_s']:.2f} s; wrote {args.run_dir / 'summary.json'}",
          file=sys.stderr)
    return 0
