"""``airo-mission validate FILE... [--json]``: check mission and pipe files.

Prints ``FILE:LINE:COL: field.path: message`` on stdout for every error of
every file (errors inside a referenced pipe file carry that file's name) and
``FILE: ok`` on stderr for each valid file. Exit code 0 when all are valid, 2
otherwise. With ``--json`` stdout holds only ``{"files": [{"path", "valid",
"errors": [{"line", "column", "path", "message"}]}]}``; a referenced pipe file
with errors gets its own entry after the mission that names it.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from airo_mission.errors import ErrorItem
from airo_mission.mission.loader import check_file

__all__ = ["register", "run", "validate_paths"]

EXIT_OK = 0
EXIT_INVALID = 2


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "validate",
        help="check mission files (and pipe files): every error with file, line and column",
        description=(
            "Check mission files against the schema, the robot's limits, the plugins and the "
            "pipe network they name, and pipe files (recognised by their 'segments' key). "
            "Exit 0 if all files are valid, 2 if any is not."
        ),
    )
    p.add_argument("files", nargs="+", metavar="FILE", help="mission or pipe files")
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    p.set_defaults(func=run)


def validate_paths(paths: list[str]) -> dict[str, list[ErrorItem]]:
    """Errors by file, in order: each path given, then pipe files they refer to.

    An error is listed once even if its file is reached twice.
    """
    by_file: dict[str, list[ErrorItem]] = {p: [] for p in paths}
    seen: set[ErrorItem] = set()
    for path in paths:
        for item in check_file(path):
            if item in seen:
                continue
            seen.add(item)
            file = item.file if item.file in by_file or item.file != path else path
            by_file.setdefault(file, []).append(item)
    return by_file


def run(args: argparse.Namespace) -> int:
    by_file = validate_paths(list(args.files))
    invalid = any(by_file.values())
    if args.json:
        doc = {
            "files": [
                {"path": f, "valid": not items, "errors": [i.as_dict() for i in items]}
                for f, items in by_file.items()
            ]
        }
        print(json.dumps(doc, indent=2))
    else:
        for f, items in by_file.items():
            for item in items:
                print(item.format())
            if not items:
                print(f"{f}: ok", file=sys.stderr)
    return EXIT_INVALID if invalid else EXIT_OK
