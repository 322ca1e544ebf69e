"""``airo-mission campaign FILE... --trials N``: Monte Carlo dry-runs and success rates."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from airo_mission.calibration.settings import (
    add_robot_arguments,
    apply_settings,
    settings_from_args,
)
from airo_mission.commands.dry_run import add_detector_argument
from airo_mission.errors import ConfigError, MissionFileError
from airo_mission.values import parse_detector

__all__ = ["register", "run"]

EXIT_OK = 0
EXIT_INVALID = 2
EXIT_INTERRUPTED = 130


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
    p.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    p.add_argument("--jobs", type=int, default=None, help="local worker processes (default: CPU count)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler, e.g. tcp://HOST:PORT")
    where.add_argument(
        "--dask-local", action="store_true", help="a local Dask cluster on loopback (--jobs workers)"
    )
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    p.add_argument("--plot", metavar="FILE", help="write a PNG plot (the sweep if there is one)")
    p.add_argument("--out", metavar="DIR", help="write campaign.json and the plots into DIR")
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
            print(str(exc), file=sys.stderr)
            bad = True
    return None if bad else loaded


def _write_outputs(doc: dict[str, Any], args: argparse.Namespace) -> None:
    from airo_mission.campaign.report import plot_campaign, plot_document, plot_sweep

    if args.out:
        out = Path(args.out)
        try:
            out.mkdir(parents=True, exist_ok=True)
            (out / "campaign.json").write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
        except OSError as exc:
            raise ConfigError(f"--out {args.out}: {exc.strerror or exc}") from None
        plot_campaign(doc, out / "campaign.png")
        if "sweep" in doc:
            plot_sweep(doc, out / "sweep.png")
    if args.plot:
        try:
            plot_document(doc, args.plot)
        except OSError as exc:
            raise ConfigError(f"--plot {args.plot}: {exc.strerror or exc}") from None


def run(args: argparse.Namespace) -> int:
    from airo_mission.campaign.campaign import run_campaign
    from airo_mission.campaign.executors import make_executor
    from airo_mission.campaign.report import format_sweep_table, format_table
    from airo_mission.campaign.seeds import check_campaign_seed
    from airo_mission.campaign.sweep import apply_parameter, parse_sweep, with_detector
    from airo_mission.robot.params import parse_set_options

    sweep = parse_sweep(args.sweep) if args.sweep else None
    check_campaign_seed(args.seed)
    if args.trials < 1:
        raise ConfigError(f"--trials must be at least 1, got {args.trials}")
    missions = _load(args.files)
    if missions is None:
        return EXIT_INVALID
    settings = settings_from_args(args.robot, None)
    missions = [apply_settings(m, settings) for m in missions]
    if args.detector:
        spec = parse_detector(args.detector)
        missions = [with_detector(m, spec) for m in missions]
    for name, value in parse_set_options(args.set).items():
        missions = [apply_parameter(m, name, value) for m in missions]
    progress = not args.json and sys.stderr.isatty()
    try:
        with make_executor(args.jobs, args.scheduler, args.dask_local) as executor:
            doc = run_campaign(
                missions,
                trials=args.trials,
                seed=args.seed,
                executor=executor,
                sweep=sweep,
                progress=progress,
            )
    except KeyboardInterrupt:
        print("airo-mission: campaign interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    _write_outputs(doc, args)
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print(format_table(doc))
        if sweep is not None:
            print(format_sweep_table(doc))
    return EXIT_OK
