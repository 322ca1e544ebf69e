"""The ``airo-mission`` command: parsing, exit codes, printing.

Each sub-command lives in its own module under :mod:`airo_mission.commands`
with ``register(subparsers)``, which adds its parser and sets ``func`` to a
callable ``(args) -> int``. Logic belongs in the packages; this module only
turns the project's own errors into messages and exit codes, so bad input
never shows a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from airo_mission import __version__
from airo_mission.errors import AiroMissionError

__all__ = ["main", "build_parser", "EXIT_OK", "EXIT_FAILED", "EXIT_INVALID", "EXIT_FAULT"]

EXIT_OK = 0
EXIT_FAILED = 1  # mission failed or aborted
EXIT_INVALID = 2  # invalid input (files, arguments)
EXIT_FAULT = 3  # the robot faulted

#: Sub-command modules in the order ``--help`` lists them.
COMMAND_MODULES = (
    "validate",
    "schema",
    "dry_run",
    "run",
    "graph",
    "plot",
    "transient",
    "campaign",
    "emulate",
    "replay",
    "export_log",
    "summarize",
    "report",
    "view",
)


class _Parser(argparse.ArgumentParser):
    """argparse that exits 2 with a one-line message (its default) but never a traceback."""

    #: The sub-command parsers by name (top-level parser only), so an argument a
    #: sub-command does not know is reported with that sub-command's usage.
    commands: dict[str, argparse.ArgumentParser]


def build_parser() -> _Parser:
    parser = _Parser(
        prog="airo-mission",
        description="Write, check, simulate and run AIRo-5.2 in-pipe robot missions.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(f"airo_mission.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"airo_mission.commands.{name}":
                continue  # command not built yet
            raise
        module.register(sub)
    parser.commands = dict(sub.choices)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        # "airo-mission dry-run: error: unrecognized arguments: -o", with dry-run's usage
        where = parser.commands.get(getattr(args, "command", None) or "", parser)
        where.error(f"unrecognized arguments: {' '.join(unknown)}")
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return EXIT_INVALID
    try:
        return int(args.func(args))
    except AiroMissionError as exc:
        print(f"airo-mission: error: {exc}", file=sys.stderr)
        return EXIT_INVALID
    except BrokenPipeError:
        return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
