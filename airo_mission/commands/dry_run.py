"""``airo-mission dry-run FILE [--seed N] [--detector SPEC] [--robot FILE] [--set NAME=VALUE] [--out DIR] [--json]``: the mission on the simulator.

Always the sim backend, whatever ``backend:`` says: the mission's sim options
if it names the simulator, else the default ones; ``--seed`` overrides the
seed; ``--detector NAME[:k=v,...]`` replaces every T-branch step's detector
(the ``detector_armed`` events record which one ran); ``--robot FILE`` and
``--set NAME=VALUE`` simulate another robot (docs/calibration.md). Exit codes: 0
completed, 1 aborted, 2 invalid input, 3 fault, 130/143 interrupted. With
``--json`` stdout holds exactly the summary document.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from airo_mission.backends.base import Backend
from airo_mission.bounded_io import check_run_files
from airo_mission.calibration.settings import (
    add_robot_arguments,
    apply_settings,
    settings_from_args,
)
from airo_mission.commands.mission_file import load_or_report
from airo_mission.commands.resume_inputs import (
    apply_recorded,
    command_overrides,
    recorded_overrides,
)
from airo_mission.engine.clock import WallClock
from airo_mission.engine.operator_script import load_operator_script
from airo_mission.engine.session import RunResult, Session
from airo_mission.engine.signals import StopRequest, stop_on_signals
from airo_mission.engine.view import fold
from airo_mission.errors import ConfigError, MissionFileError
from airo_mission.exit_codes import ExitCode
from airo_mission.mission.loader import LoadedMission
from airo_mission.operator.monitor import monitor_for
from airo_mission.operator.outputs import LiveOutputs, add_live_arguments
from airo_mission.output_files import json_text
from airo_mission.parameter_ranges import check_parameter_ranges
from airo_mission.printable import printable
from airo_mission.report.record import check_operator, record_job
from airo_mission.robot.params import parse_set_options
from airo_mission.telemetry.run_lock import RunDirClaim, claim_existing, claim_run_dir
from airo_mission.values import check_seed, parse_detector

__all__ = ["register", "run", "run_mission_command", "print_result", "add_common_arguments", "add_detector_argument",
           "load_or_report"]

EXIT_INVALID = ExitCode.INVALID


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
    p.add_argument("--seed", type=int, metavar="N", help="simulator seed in [0, 2**63) (default: the mission's)")
    p.add_argument(
        "--realtime", action="store_true", help="run the simulator on the wall clock (50 ms ticks), to train on the live view"
    )
    add_detector_argument(p)
    p.add_argument(
        "--set", dest="sets", action="append", metavar="NAME=VALUE",
        help="a robot, noise, trajectory or threshold parameter for this run, as campaign --set (repeatable)",
    )
    add_robot_arguments(p, with_set=False)  # --robot FILE; --set above takes robot and noise names too
    p.set_defaults(func=run)


TIGHT_TURN_TICKS = 3.0
"""A simulated turn that started fewer host periods of travel than this inside its late limit is called tight: over
CAN the odometry's 0.1 mm rounding moves the switch a tick and a CPU-starved host another (docs/can-protocol.md,
"Timing, resolution and the traverse torque": a 2.6-tick margin in the dry-run jammed over CAN under load)."""


def tight_turns(ground_truth: Mapping[str, Any] | None, period_s: float = 0.05) -> list[str]:
    """Why an operator should not trust a dry-run's passed turn: those that started within :data:`TIGHT_TURN_TICKS`.

    From the simulator's ground truth (a dry-run's, never a robot's): each
    passed traverse judged by where its turn started (the window model's
    ``late_limit_m``; the swept model judges while bending and has none).
    """
    notes = []
    for t in (ground_truth or {}).get("traverses") or ():
        limit, turn, speed = t.get("late_limit_m"), t.get("turn_distance_past_loss_m"), t.get("speed_mps")
        if not t.get("passed") or limit is None or turn is None or not speed:
            continue
        margin_m = float(limit) - float(turn)
        ticks = margin_m / (float(speed) * period_s)
        if ticks < TIGHT_TURN_TICKS:
            notes.append(
                f"the turn at segment {t['tee_index']} started {margin_m * 1000:.1f} mm ({ticks:.1f} ticks at "
                f"{float(speed):.3f} m/s) inside its late limit ({float(limit) * 1000:.1f} mm past the edge): on the "
                "robot a tick of timing or odometry rounding can make it late; a slower approach widens the margin"
            )
    return notes


def print_result(result: RunResult, as_json: bool) -> None:
    """The summary (``--json``: the document on stdout, the text on stderr); names and reasons escaped.

    Under each step, why every failed attempt failed (the ``retry`` events),
    so ``attempts 3`` comes with its two reasons; a resumed run says so. A
    summary that could not be written (a full disk) is said on stderr, and
    the exit code is then 3.
    """
    if result.recording_error is not None:
        print(f"airo-mission: error: {printable(result.recording_error)}", file=sys.stderr)
    s = result.summary
    if as_json:
        print(json_text(s))
        out = sys.stderr
    else:
        out = sys.stdout
    print(f"{printable(s['mission'])}: {s['result']} ({printable(s['reason'])})", file=out)
    retries = fold(result.events or ()).retries  # the run's one fold (engine/view.py)
    for step in s["steps"]:
        extra = f", {len(step['detections'])} detection(s)" if step["detections"] else ""
        print(
            f"  step {step['index']} {step['kind']}: {step['result']}, attempts {step['attempts']}, "
            f"{step['duration_s']:.2f} s{extra}"
            + (f" - {printable(step['reason'])}" if step["result"] != "completed" else ""),
            file=out,
        )
        for retry in (r for r in retries if r.step == step["index"]):
            print(f"    attempt {retry.failed_attempt} failed: {printable(retry.reason)}", file=out)
    for note in tight_turns(result.ground_truth):
        print(f"  note: {note}", file=out)
    for resume in s.get("resumes") or ():
        print(
            f"  resumed from checkpoint {resume.get('checkpoint')} at step {resume.get('step')}, "
            f"attempt {resume.get('attempt')} (t {resume.get('checkpoint_t_s')} s)",
            file=out,
        )
    print(f"  sim time {s['sim_time_s']:.2f} s, wall time {s['wall_time_s']:.2f} s, seed {s['seed']}", file=out)
    if result.run_dir is not None:
        print(f"  run directory: {printable(result.run_dir)}", file=out)


def run_mission_command(
    args: argparse.Namespace,
    *,
    backend_name: str | None,
    seed: int | None,
    resume: Path | None = None,
    make_backend: Callable[[LoadedMission, Path], Backend] | None = None,
    detector_override: dict[str, dict[str, Any]] | None = None,
    prepare: Callable[[LoadedMission], LoadedMission] | None = None,
    backend_label: str | None = None,
) -> int:
    """Load (then ``prepare`` the mission: ``--set``), claim the run directory, run under the signal handlers, print.

    The run directory (``--out``, the default ``runs/<name>-<UTC>``, or with
    ``resume`` the resumed one) is claimed here and held until the run ends
    (:mod:`airo_mission.telemetry.run_lock`); ``make_backend(loaded, run_dir)``
    builds a backend that writes its own files there (the CAN frame log). An
    OS error that names no file (a full disk on ``write()``) is reported
    against the run directory. ``prepare`` changes the loaded mission first
    (``--robot``/``--set``).
    """
    operator = check_operator(getattr(args, "operator", None))  # before anything runs
    script = _operator_script(args)
    if script is _INVALID:
        return EXIT_INVALID
    loaded = load_or_report(args.file)
    if loaded is None:
        return EXIT_INVALID
    if prepare is not None:
        loaded = prepare(loaded)
    loaded, detector_override, overrides = _inputs(args, loaded, resume, detector_override)
    outputs = LiveOutputs.prepare(args, loaded.mission.name)  # --console/--foxglove bound before any run file
    claim: RunDirClaim | None = None
    try:
        claim = claim_existing(resume) if resume is not None else claim_run_dir(args.out, loaded.mission.name)
        if resume is not None:
            check_run_files(claim.path)  # what the resume will read: bounded, one line if hostile
        backend = make_backend(loaded, claim.path) if make_backend is not None else None
        stop = StopRequest()
        session = Session(
            loaded, backend_name=backend_name, backend=backend, out_dir=args.out, seed=seed, stop=stop,
            resume=resume, detector_override=detector_override, operator_script=script, run_dir_claim=claim,
            operator=operator, backend_label=backend_label, overrides=overrides,
            clock=WallClock() if getattr(args, "realtime", False) else None,
        )
        result = _run_session(args, session, stop, outputs)
        if result.run_dir is not None:
            # as the run's own records: a simulated run's are atomic by rename, a real-time one's also fsynced
            record_job(result.run_dir, loaded.pipe, operator, durable=session.durable)
    except OSError as exc:
        if exc.filename is None and not isinstance(exc, BrokenPipeError) and claim is not None:
            raise ConfigError(f"cannot write the run directory {claim.path}: {exc.strerror or exc}") from None
        raise
    finally:
        outputs.close()
        if claim is not None:
            claim.release()
    print_result(result, args.json)
    return result.exit_code


def _inputs(
    args: argparse.Namespace, loaded: LoadedMission, resume: Path | None,
    detector_override: dict[str, dict[str, Any]] | None,
) -> tuple[LoadedMission, dict[str, dict[str, Any]] | None, dict[str, Any]]:
    """The overrides given on the command line, or on a resume without any, the first segment's own again.

    A resumed segment runs with exactly the first segment's ``--detector``/``--set``/``--robot``
    (commands/resume_inputs.py); given ones are checked against them by the session (engine/identity.py).
    """
    overrides = command_overrides(args)
    if resume is not None and not overrides:
        overrides = recorded_overrides(resume)
        loaded, detector_override = apply_recorded(loaded, overrides)
    return loaded, detector_override, overrides


#: :func:`_operator_script`'s answer for a script with errors (they are printed)
_INVALID: Any = object()


def _operator_script(args: argparse.Namespace) -> Any:
    """``--operator-script FILE`` loaded (None without one; :data:`_INVALID` after printing its errors)."""
    if getattr(args, "operator_script", None) is None:
        return None
    try:
        return load_operator_script(args.operator_script)
    except MissionFileError as exc:
        for item in exc.errors:
            print(item.format(), file=sys.stderr)
        return _INVALID


def _run_session(args: argparse.Namespace, session: Session, stop: StopRequest, outputs: LiveOutputs) -> RunResult:
    """The run under the signal handlers, the live outputs and the terminal's monitor."""
    outputs.attach(session)
    live = not (args.json or getattr(args, "quiet", False))
    with stop_on_signals(stop), outputs.running(), monitor_for(session, live=live) as monitor:
        return session.run(idle=monitor.idle)


def _with_sets(sets: dict[str, float]) -> Callable[[LoadedMission], LoadedMission]:
    """``--set NAME=VALUE`` applied as ``campaign --set`` applies it (robot, noise, trajectory, threshold).

    The campaign package (and numpy's statistics with it) is imported only when there is a ``--set``.
    """
    if not sets:
        return lambda loaded: loaded
    from airo_mission.campaign.sweep import apply_parameter

    def prepare(loaded: LoadedMission) -> LoadedMission:
        for name, value in sets.items():
            loaded = apply_parameter(loaded, name, value)
        return loaded

    return prepare


def run(args: argparse.Namespace) -> int:
    check_seed(args.seed)
    detector = parse_detector(args.detector) if args.detector is not None else None
    sets = check_parameter_ranges(parse_set_options(args.sets))
    settings = settings_from_args(args.robot, None)
    with_sets = _with_sets(sets)

    def prepare(loaded: LoadedMission) -> LoadedMission:
        return with_sets(apply_settings(loaded, settings))

    return run_mission_command(args, backend_name="sim", seed=args.seed, detector_override=detector, prepare=prepare)
