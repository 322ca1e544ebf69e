"""``airo-mission run FILE [--backend NAME] [--out DIR] [--json]``: the mission on its backend.

The backend is the mission's ``backend:`` unless ``--backend`` names another
one (any registered backend, plugins included). Hardware backends run on the
wall clock's drift-free 50 ms schedule. Exit codes as ``dry-run``.
"""

from __future__ import annotations

import argparse
from typing import Any

from airo_mission.commands.dry_run import add_common_arguments, run_mission_command

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "run",
        help="run a mission on its backend (or --backend NAME)",
        description=(
            "Run the mission on the backend it names (sim, can, replay or a plugin), or the one given "
            "with --backend. Exit 0 completed, 1 aborted, 2 invalid input, 3 fault, 130/143 interrupted."
        ),
    )
    add_common_arguments(p)
    p.add_argument("--backend", metavar="NAME", help="backend to use instead of the mission's")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    return run_mission_command(args, backend_name=args.backend, seed=None)
