"""``airo-mission dry-run FILE [--seed N] [--detector SPEC] [--out DIR] [--json]``: the mission on the simulator.

Always the sim backend, whatever ``backend:`` says: the mission's sim options
if it names the simulator, else the default ones; ``--seed`` overrides the
seed; ``--detector NAME[:k=v,...]`` replaces every T-branch step's detector
(the ``detector_armed`` events record which one ran). Exit codes: 0
completed, 1 aborted, 2 invalid input, 3 fault, 130/143 interrupted. With
``--json`` stdout holds exactly the summary document.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from airo_mission.backends.base import Backend
from airo_mission.engine.clock import WallClock
from airo_mission.engine.operator_script import load_operator_script
from airo_mission.engine.session import RunResult, Session
from airo_mission.engine.signals import StopRequest, stop_on_signals
from airo_mission.errors import MissionFileError
from airo_mission.mission.loader import LoadedMission, load_mission
from airo_mission.operator.monitor import monitor_for
from airo_mission.operator.outputs import LiveOutputs, add_live_arguments
from airo_mission.report.record import check_operator, record_job
from airo_mission.telemetry.run_dir import make_run_dir
from airo_mission.values import parse_detector

__all__ = ["register", "run", "run_mission_command", "print_result", "add_common_arguments", "add_detector_argument"]

EXIT_INVALID = 2


def add_common_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE", help="mission file")
    p.add_argument("--out", type=Path, metavar="DIR", help="run directory to create (default runs/<name>-<UTC>)")
    p.add_argument("--json", action="store_true", help="print only the summary document on stdout")
    p.add_argument("--operator", metavar="NAME", help="who drives the robot (job.json, in the report's header)")
    p.add_argument(
        "--operator-script",
        type=Path,
        metavar="FILE",
        help="operator commands at set times: a YAML list of {at_s | at_m, command, args} (docs/operating.md)",
    )
    p.add_argument(
        "--quiet", action="store_true", help="no live view on a terminal: one status line per second on stderr"
    )
    add_live_arguments(p)


def add_detector_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--detector",
        metavar="NAME[:k=v,...]",
        help="detector for every T-branch step instead of the mission's, e.g. sea_torque:threshold_sigma=4",
    )


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "dry-run",
        help="run a mission on the simulator and write a run directory",
        description=(
            "Run the mission on the sim backend, whatever its backend: says. Writes mission.yaml, "
            "telemetry.csv, events.jsonl and summary.json into the run directory. "
            "Exit 0 completed, 1 aborted, 2 invalid input, 3 fault, 130/143 interrupted."
        ),
    )
    add_common_arguments(p)
    p.add_argument("--seed", type=int, metavar="N", help="simulator seed (default: the mission's)")
    p.add_argument(
        "--realtime", action="store_true", help="run the simulator on the wall clock (50 ms ticks), to train on the live view"
    )
    add_detector_argument(p)
    p.set_defaults(func=run)


def load_or_report(path: str) -> LoadedMission | None:
    """The loaded mission, or None after printing the loader's error lines on stderr."""
    try:
        return load_mission(path)
    except MissionFileError as exc:
        for item in exc.errors:
            print(item.format(), file=sys.stderr)
        if not exc.errors:
            print(str(exc), file=sys.stderr)
        return None


def print_result(result: RunResult, as_json: bool) -> None:
    s = result.summary
    if as_json:
        print(json.dumps(s, indent=2))
        out = sys.stderr
    else:
        out = sys.stdout
    print(f"{s['mission']}: {s['result']} ({s['reason']})", file=out)
    for step in s["steps"]:
        extra = f", {len(step['detections'])} detection(s)" if step["detections"] else ""
        print(
            f"  step {step['index']} {step['kind']}: {step['result']}, attempts {step['attempts']}, "
            f"{step['duration_s']:.2f} s{extra}" + (f" - {step['reason']}" if step["result"] != "completed" else ""),
            file=out,
        )
    print(f"  sim time {s['sim_time_s']:.2f} s, wall time {s['wall_time_s']:.2f} s, seed {s['seed']}", file=out)
    if result.run_dir is not None:
        print(f"  run directory: {result.run_dir}", file=out)


def run_mission_command(
    args: argparse.Namespace,
    *,
    backend_name: str | None,
    seed: int | None,
    resume: Path | None = None,
    make_backend: Callable[[LoadedMission, Path], Backend] | None = None,
    detector_override: dict[str, dict[str, Any]] | None = None,
) -> int:
    """Load, run under the signal handlers, print; ``make_backend(loaded, run_dir)`` builds the backend.

    With ``make_backend`` the run directory is made here (the backend needs
    it for its own files, e.g. the CAN frame log) or, with ``resume``, is the
    resumed one.
    """
    operator = check_operator(getattr(args, "operator", None))  # before anything runs
    script = None
    if getattr(args, "operator_script", None) is not None:
        try:
            script = load_operator_script(args.operator_script)
        except MissionFileError as exc:
            for item in exc.errors:
                print(item.format(), file=sys.stderr)
            return EXIT_INVALID
    loaded = load_or_report(args.file)
    if loaded is None:
        return EXIT_INVALID
    outputs = LiveOutputs.prepare(args, loaded.mission.name)  # --console/--foxglove bound before any run file
    try:
        backend: Backend | None = None
        out = args.out
        if make_backend is not None:
            run_dir = Path(resume) if resume is not None else make_run_dir(out, loaded.mission.name)
            backend = make_backend(loaded, run_dir)
            out = run_dir
        stop = StopRequest()
        session = Session(
            loaded, backend_name=backend_name, backend=backend, out_dir=out, seed=seed, stop=stop, resume=resume,
            detector_override=detector_override, operator_script=script,
            clock=WallClock() if getattr(args, "realtime", False) else None,
        )
        outputs.attach(session)
        live = not (args.json or getattr(args, "quiet", False))
        with stop_on_signals(stop), outputs.running(), monitor_for(session, live=live) as monitor:
            result = session.run(idle=monitor.idle)
    finally:
        outputs.close()
    if result.run_dir is not None:
        record_job(result.run_dir, loaded.pipe, operator)
    print_result(result, args.json)
    return result.exit_code


def run(args: argparse.Namespace) -> int:
    detector = parse_detector(args.detector) if args.detector else None
    return run_mission_command(args, backend_name="sim", seed=args.seed, detector_override=detector)
