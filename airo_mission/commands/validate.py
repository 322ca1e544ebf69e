"""``airo-mission validate FILE... [--json]``: check mission and pipe files.

Prints ``FILE:LINE:COL: field.path: message`` on stdout for every error of
every file (errors inside a referenced pipe file carry that file's name).
Warnings — settings that validate but cannot work as meant — are printed as
``FILE:LINE:COL: field.path: warning: message`` on stderr, before the
``FILE: ok`` line a file without errors gets there, so stdout stays the list
of errors. Exit code 0 when all files are valid (warnings or not), 2
otherwise. With ``--json`` stdout holds only ``{"files": [{"path", "valid",
"errors": [...], "warnings": [...]}]}`` (each item ``{"line", "column",
"path", "message"}``); a referenced pipe file with errors gets its own entry
after the mission that names it.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from airo_mission.errors import ErrorItem
from airo_mission.exit_codes import ExitCode
from airo_mission.mission.loader import check_file_report

__all__ = ["register", "run", "validate_paths", "validate_report", "warning_line"]

EXIT_OK = ExitCode.OK
EXIT_INVALID = ExitCode.INVALID


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "validate",
        help="check mission files (and pipe files): every error with file, line and column",
        description=(
            "Check mission files against the schema, the robot's limits, the plugins and the "
            "pipe network they name, and pipe files (recognised by their 'segments' key). "
            "Warnings (settings that cannot work as meant) do not fail the check. "
            "Exit 0 if all files are valid, 2 if any is not."
        ),
    )
    p.add_argument("files", nargs="+", metavar="FILE", help="mission or pipe files")
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    p.set_defaults(func=run)


def validate_report(paths: list[str]) -> tuple[dict[str, list[ErrorItem]], dict[str, list[ErrorItem]]]:
    """(errors by file, warnings by file), in order: each path given, then pipe files they refer to.

    An error is listed once even if its file is reached twice.
    """
    by_file: dict[str, list[ErrorItem]] = {p: [] for p in paths}
    warnings: dict[str, list[ErrorItem]] = {p: [] for p in paths}
    seen: set[ErrorItem] = set()
    for path in paths:
        errors, advice = check_file_report(path)
        for item in errors:
            if item in seen:
                continue
            seen.add(item)
            file = item.file if item.file in by_file or item.file != path else path
            by_file.setdefault(file, []).append(item)
        for item in advice:
            if item not in warnings[path]:
                warnings[path].append(item)
    for file in by_file:
        warnings.setdefault(file, [])
    return by_file, warnings


def validate_paths(paths: list[str]) -> dict[str, list[ErrorItem]]:
    """Errors by file, in order: each path given, then pipe files they refer to."""
    return validate_report(paths)[0]


def warning_line(item: ErrorItem) -> str:
    """``FILE:LINE:COL: path: warning: message``, as compilers print warnings."""
    return f"{item.file}:{item.line}:{item.column}: {item.path or '<root>'}: warning: {item.message}"


def run(args: argparse.Namespace) -> int:
    by_file, warnings = validate_report(list(args.files))
    invalid = any(by_file.values())
    if args.json:
        doc = {
            "files": [
                {"path": f, "valid": not items, "errors": [i.as_dict() for i in items],
                 "warnings": [w.as_dict() for w in warnings[f]]}
                for f, items in by_file.items()
            ]
        }
        print(json.dumps(doc, indent=2))
    else:
        for f, items in by_file.items():
            for item in items:
                print(item.format())
            for item in warnings[f]:
                print(warning_line(item), file=sys.stderr)
            if not items:
                n = len(warnings[f])
                note = f" ({n} warning{'s' if n != 1 else ''})" if n else ""
                print(f"{f}: ok{note}", file=sys.stderr)
    return EXIT_INVALID if invalid else EXIT_OK
