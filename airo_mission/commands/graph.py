"""``airo-mission graph FILE [--format mermaid]``: the compiled state machine as a diagram.

Mermaid ``stateDiagram-v2`` text on stdout, drawn by ``transitions`` without
Graphviz. Exit 0, or 2 for an invalid mission.
"""

from __future__ import annotations

import argparse
from typing import Any

from airo_mission.commands.mission_file import load_or_report
from airo_mission.engine.machine import mermaid
from airo_mission.engine.plan import make_plan
from airo_mission.exit_codes import ExitCode
from airo_mission.printable import printable

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "graph",
        help="print the mission's compiled state machine (Mermaid stateDiagram-v2)",
        description="Compile the mission and print its state machine as Mermaid stateDiagram-v2 text.",
    )
    p.add_argument("file", metavar="FILE", help="mission file")
    p.add_argument("--format", choices=["mermaid"], default="mermaid", help="diagram format")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    loaded = load_or_report(args.file)
    if loaded is None:
        return ExitCode.INVALID
    plan = make_plan(loaded)
    labels = {f"step{i}": f"step{i} {kind}" for i, kind in enumerate(plan.kinds)}
    print(mermaid(plan.spec, title=printable(loaded.mission.name), labels=labels), end="")
    return 0
