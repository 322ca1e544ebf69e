"""``airo-mission campaign FILE... --trials N``: Monte Carlo dry-runs and success rates.

``--out DIR`` follows the rule of every command that writes a directory: a
new or empty directory, claimed and locked for the campaign
(:mod:`airo_mission.telemetry.run_lock`). SIGINT/SIGTERM stop the workers,
keep the finished trials (``campaign.json`` with ``"partial": true``, the
table or JSON on stdout) and exit 130/143. ``--jobs`` above the CPU count is
capped with a note unless ``--jobs-force``. docs/campaigns.md has the rest.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Any

from airo_mission.calibration.settings import (
    add_robot_arguments,
    apply_settings,
    settings_from_args,
)
from airo_mission.commands.dry_run import add_detector_argument
from airo_mission.engine.signals import StopRequest, stop_on_signals
from airo_mission.errors import ConfigError, MissionFileError
from airo_mission.exit_codes import ExitCode
from airo_mission.output_files import check_figure_path, json_text, write_text_atomic
from airo_mission.parameter_ranges import check_parameter_ranges
from airo_mission.printable import printable
from airo_mission.telemetry.run_lock import claim_run_dir
from airo_mission.values import check_seed, parse_detector

__all__ = ["register", "run"]

EXIT_OK = ExitCode.OK
EXIT_INVALID = ExitCode.INVALID


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "campaign",
        help="Monte Carlo dry-runs: T-branch success rates with 95%% intervals",
        description=(
            "Dry-run each mission N times on the simulator with seeds derived from --seed "
            "and report first-attempt T-branch success, mission success with retries, "
            "attempts, detection latency, false triggers, missed junctions and failed "
            "traverses. Results do not depend on --jobs or the executor."
        ),
    )
    p.add_argument("files", nargs="+", metavar="FILE", help="mission files")
    p.add_argument("--trials", type=int, required=True, help="trials per mission (and sweep point)")
    p.add_argument("--seed", type=int, default=0, help="campaign seed in [0, 2**63) (default 0)")
    p.add_argument("--jobs", type=int, default=None, help="local worker processes (default and cap: CPU count)")
    p.add_argument(
        "--jobs-force", action="store_true", help="run more --jobs than CPUs (otherwise capped, with a note)"
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler, e.g. tcp://HOST:PORT")
    where.add_argument(
        "--dask-local", action="store_true", help="a local Dask cluster on loopback (--jobs workers)"
    )
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    p.add_argument("--plot", metavar="FILE", help="write a PNG plot (the sweep if there is one)")
    p.add_argument(
        "--out", metavar="DIR", help="write campaign.json and the plots into DIR (new or empty, as for dry-run)"
    )
    p.add_argument(
        "--sweep",
        metavar="NAME=V1,V2,...",
        help="sweep a robot parameter, threshold_deg or threshold_sigma, a noise field "
        "(psi2_sigma_deg) or a trajectory field",
    )
    p.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        help="fix a parameter for every trial (same names as --sweep); repeatable",
    )
    add_detector_argument(p)
    add_robot_arguments(p, with_set=False)  # --set above takes robot and noise names too
    p.set_defaults(func=run)


def _load(files: list[str]) -> list[Any] | None:
    from airo_mission.mission.loader import load_mission

    loaded, bad = [], False
    for file in files:
        try:
            loaded.append(load_mission(file))
        except MissionFileError as exc:
            for item in exc.errors:
                print(printable(item.format()), file=sys.stderr)
            if not exc.errors:
                print(printable(str(exc)), file=sys.stderr)
            bad = True
    return None if bad else loaded


def _write_outputs(doc: dict[str, Any], args: argparse.Namespace, out: Path | None) -> None:
    """``--out`` (campaign.json and plots, in the claimed directory) and ``--plot``, each file atomically."""
    from airo_mission.campaign.report import plot_campaign, plot_document, plot_sweep

    if out is not None:
        write_text_atomic(out / "campaign.json", json_text(doc) + "\n")
        plot_campaign(doc, out / "campaign.png")
        if "sweep" in doc:
            plot_sweep(doc, out / "sweep.png")
    if args.plot:
        plot_document(doc, args.plot)


def _add_reproduce(doc: dict[str, Any], detector: str | None, sets: list[str] | None) -> None:
    """Each failing trial of a mission as written gets the dry-run command line that reproduces it."""
    extra = f" --detector {shlex.quote(detector)}" if detector is not None else ""
    extra += "".join(f" --set {shlex.quote(item)}" for item in sets or [])
    for m in doc["missions"]:
        for f in m.get("failing_trials") or []:
            f["reproduce"] = f"airo-mission dry-run {shlex.quote(str(m['mission']))} --seed {f['seed']}{extra}"


def _prepared_missions(args: argparse.Namespace, sets: dict[str, float]) -> list[Any] | None:
    """The mission files with ``--robot``, ``--detector`` and ``--set`` applied (None: one did not load).

    Apart from :func:`run` to keep its complexity under the project's bound (issue 24).
    """
    from airo_mission.campaign.sweep import apply_parameter, with_detector

    missions = _load(args.files)
    if missions is None:
        return None
    settings = settings_from_args(args.robot, None)
    missions = [apply_settings(m, settings) for m in missions]
    if args.detector is not None:
        spec = parse_detector(args.detector)
        missions = [with_detector(m, spec) for m in missions]
    for name, value in sets.items():
        missions = [apply_parameter(m, name, value) for m in missions]
    return missions


def _print_document(doc: dict[str, Any], as_json: bool, swept: bool) -> None:
    """The campaign on stdout: one JSON document, or the table (and the sweep's table after it).

    Apart from :func:`run` to keep its complexity under the project's bound (issue 24).
    """
    from airo_mission.campaign.report import format_sweep_table, format_table

    if as_json:
        print(json_text(doc))
    else:
        print(format_table(doc))
        if swept:
            print(format_sweep_table(doc))
    sys.stdout.flush()


def run(args: argparse.Namespace) -> int:
    from airo_mission.campaign.campaign import run_campaign
    from airo_mission.campaign.executors import cap_jobs, make_executor
    from airo_mission.campaign.sweep import parse_sweep
    from airo_mission.robot.params import parse_set_options

    check_seed(args.seed)
    sweep = parse_sweep(args.sweep) if args.sweep else None
    if args.trials < 1:
        raise ConfigError(f"--trials must be at least 1, got {args.trials}")
    if args.plot:
        check_figure_path(args.plot)
    jobs, note = cap_jobs(args.jobs, args.jobs_force)
    sets = check_parameter_ranges(parse_set_options(args.set))
    missions = _prepared_missions(args, sets)
    if missions is None:
        return EXIT_INVALID
    if note:
        print(f"airo-mission: note: {note}", file=sys.stderr)
    claim = claim_run_dir(Path(args.out), "campaign") if args.out else None
    try:
        progress = not args.json and sys.stderr.isatty()
        stop = StopRequest()
        with stop_on_signals(stop, raise_at_once=True), make_executor(jobs, args.scheduler, args.dask_local) as executor:
            doc = run_campaign(
                missions,
                trials=args.trials,
                seed=args.seed,
                executor=executor,
                sweep=sweep,
                progress=progress,
                keep_partial=True,
                stop=stop,
            )
        _add_reproduce(doc, args.detector, args.set)
        # Printed before the files are written: a full or read-only --out loses nothing that was computed.
        _print_document(doc, args.json, sweep is not None)
        _write_outputs(doc, args, claim.path if claim is not None else None)
    finally:
        if claim is not None:
            claim.release()
    if doc["partial"]:
        where = f", written to {args.out}" if args.out else ""
        print(f"airo-mission: campaign interrupted: {doc['campaign']['trials_run']} finished trials kept{where}",
              file=sys.stderr)
        return stop.exit_code
    return EXIT_OK
