"""``airo-mission report DIR [-o FILE] [--format html|md|pdf] [--pipe FILE]``: the inspection report.

``DIR`` is a run directory (from ``run``/``dry-run``) or a campaign output
directory (``campaign --out``). One self-contained file: HTML with embedded
images (default), Markdown, or PDF (the ``report`` extra). The default
output is ``DIR/report.<format>``; ``-o`` must end in the format's extension
(the format is taken from it when ``--format`` is not given), and the file
is written atomically. ``--pipe`` gives the pipe network of an older run
directory that has no ``pipe.yaml``. Exit 0, or 2 with one line.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from airo_mission.errors import ConfigError

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "report",
        help="the inspection report of a run or campaign directory (HTML, Markdown or PDF)",
        description=(
            "Header (job, times, robot), summary, the route as a plan view, the observations table at "
            "chainage, plots against distance, faults. One self-contained file."
        ),
    )
    p.add_argument("run_dir", metavar="DIR", type=Path, help="a run directory or a campaign --out directory")
    p.add_argument("-o", "--output", type=Path, metavar="FILE", help="file to write (default DIR/report.FORMAT)")
    p.add_argument("--format", choices=("html", "md", "pdf"), help="output format (default: from -o, else html)")
    p.add_argument("--pipe", metavar="FILE", help="pipe file of a run directory that has no pipe.yaml")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from airo_mission.mission.loader import load_pipe
    from airo_mission.output_files import check_output, write_atomic
    from airo_mission.report.builder import build_report
    from airo_mission.telemetry.record import open_run

    open_run(args.run_dir, what="report")  # a run still writing it: exit 2, nothing written
    fmt = args.format
    if fmt is None:
        suffix = args.output.suffix.lower().lstrip(".") if args.output is not None else ""
        fmt = {"htm": "html", "markdown": "md"}.get(suffix, suffix) if suffix in ("html", "htm", "md", "markdown",
                                                                                 "pdf") else "html"
    extensions = {"html": (".html", ".htm"), "md": (".md", ".markdown"), "pdf": (".pdf",)}[fmt]
    if args.output is not None:
        out = check_output(args.output, extensions)
    else:
        if not args.run_dir.is_dir():
            raise ConfigError(f"{args.run_dir}: not a run directory")
        out = args.run_dir / f"report.{fmt}"
    pipe = None
    if args.pipe is not None:
        try:
            pipe = load_pipe(Path(args.pipe).name, Path(args.pipe).parent)
        except Exception as exc:  # noqa: BLE001 - MissionFileError lists its items; one line here
            raise ConfigError(f"--pipe {args.pipe}: {str(exc).splitlines()[0][:160]}") from None
    data = build_report(args.run_dir, fmt, pipe=pipe)
    write_atomic(out, data)
    print(f"wrote {out}", file=sys.stderr)
    return 0
