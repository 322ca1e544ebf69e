"""``airo-mission schema [-o FILE] [--pipe] [--no-plugins]``: the JSON Schema of mission (or pipe) files.

With the installed plugins' backends, detectors and step kinds and their
parameter models, so an editor checks a plugin's parameters as ``validate``
does; ``--no-plugins`` gives the checked-in copy (``schema/mission.schema.json``).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from airo_mission.mission.schema import schema_text
from airo_mission.output_files import write_text_atomic
from airo_mission.printable import printable

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "schema",
        help="print the JSON Schema of mission files (draft 2020-12)",
        description=(
            "Print the JSON Schema of mission files, or of pipe network files with --pipe. "
            "Editors use it through a '# yaml-language-server: $schema=...' first line. "
            "Installed plugins' backends, detectors and step kinds are included with their parameters."
        ),
    )
    p.add_argument("-o", "--output", metavar="FILE", help="write the schema to FILE")
    p.add_argument("--pipe", action="store_true", help="the schema of pipe network files")
    p.add_argument("--no-plugins", dest="plugins", action="store_false",
                   help="this distribution's backends and detectors only (the checked-in schema/mission.schema.json)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    skipped: list[str] = []
    text = schema_text(pipe=args.pipe, plugins=args.plugins, skipped=skipped)
    for line in skipped:  # a broken plugin disables only itself; stdout stays the schema alone
        sys.stderr.write(f"airo-mission: warning: {printable(line)}; left out of the schema\n")
    if not args.output:
        sys.stdout.write(text)
        return 0
    write_text_atomic(args.output, text)  # a ConfigError names the file and the cause (exit 2)
    return 0
