"""``airo-mission view RUN_DIR [--console [HOST:]PORT]``: the web console over a finished run.

The same page as a live run's console, read-only, with a timeline slider
to scrub through the run (the state, plots and event log at any moment).
Serves until Ctrl-C or SIGTERM (exit 0); a directory that is not a readable
run is exit 2 before anything listens.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path
from typing import Any

from airo_mission.operator.outputs import require_extra
from airo_mission.telemetry.record import open_run

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "view",
        help="serve the web console over a finished run (read-only, scrub the timeline)",
        description="Serve the web console over a recorded run directory until Ctrl-C. Exit 0, or 2 for a "
                    "directory that is not a readable run.",
    )
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a run directory (telemetry.csv, events.jsonl)")
    p.add_argument("--console", default="8080", metavar="[HOST:]PORT",
                   help="where to serve (default 127.0.0.1:8080; port 0 picks a free one)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    require_extra("--console", "console")
    from airo_mission.operator.console.app import create_app
    from airo_mission.operator.console.replay import ReplaySource
    from airo_mission.operator.console.server import ConsoleServer, parse_bind

    open_run(args.run_dir, what="view")  # a run still being written: its live console is the way to follow it
    source = ReplaySource(args.run_dir)  # ConfigError (exit 2) before anything listens
    server = ConsoleServer(*parse_bind(args.console))
    done = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: done.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        app = create_app(source, allowed_hosts=server.allowed_hosts)
        server.start(app, announce=False)  # no token: nothing can be commanded
        print(f"airo-mission console: {server.url.split('?')[0]} (read-only: {args.run_dir}; Ctrl-C stops)",
              file=sys.stderr, flush=True)
        while not done.wait(0.5):
            pass
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        server.stop()
    return 0
