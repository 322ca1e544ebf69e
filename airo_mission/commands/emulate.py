"""``airo-mission emulate --interface I --channel C [--pipe P] [--seed N] [--duration-s S]``.

The robot side of the CAN protocol in real time on any python-can bus: the
simulator's plant and firmware behind the DBC frames (see
:mod:`airo_mission.backends.can.emulator`). Runs until Ctrl-C or the
duration; exit 0. ``--inject`` spoils the robot's side of the link for a fault
drill (:mod:`airo_mission.backends.can.faults`).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import can

from airo_mission.backends.can.emulator import Emulator
from airo_mission.backends.can.faults import FaultyBus, parse_fault_plan
from airo_mission.backends.can.sil import build_sim, sim_for_mission
from airo_mission.calibration.settings import (
    add_robot_arguments,
    apply_settings,
    settings_from_args,
)
from airo_mission.errors import BackendError, ConfigError
from airo_mission.mission.loader import load_mission, load_pipe
from airo_mission.mission.model import NoiseOptions, SimOptions
from airo_mission.robot.params import apply_overrides, robot_profile

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "emulate",
        help="run the robot emulator on a CAN bus (real time)",
        description=(
            "Emulate the AIRo-5.2 on a python-can bus: the simulator behind the robot's CAN protocol, "
            "at 20 Hz in real time, until Ctrl-C or --duration-s. Exit 0; 2 for bad options or a bus "
            "that cannot be opened."
        ),
    )
    p.add_argument("--interface", required=True, help="python-can interface (virtual, socketcan, udp_multicast, ...)")
    p.add_argument("--channel", required=True, help="python-can channel (vcan0, 239.74.163.2, ...)")
    p.add_argument("--bitrate", type=int, help="bit rate, for interfaces that need one")
    p.add_argument("--pipe", default="courses/A", help="pipe network: built-in course or pipe file (default courses/A)")
    p.add_argument(
        "--mission",
        metavar="FILE",
        help="build the simulator as dry-run does for this mission (its pipe, robot, torque); overrides --pipe",
    )
    p.add_argument("--seed", type=int, default=0, help="simulator seed (default 0)")
    p.add_argument("--torque-nm", type=float, default=-1.0, help="the firmware's control torque (default -1.0)")
    p.add_argument("--duration-s", type=float, help="stop after this many seconds")
    p.add_argument("--inject", metavar="SPEC", help="fault drill, e.g. drop_rate=0.1,delay_s=0.02")
    p.add_argument("--json", action="store_true", help="print the emulator's statistics as JSON at the end")
    add_robot_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.duration_s is not None and args.duration_s <= 0:
        raise ConfigError("--duration-s must be positive")
    if args.seed < 0:
        raise ConfigError("--seed must not be negative")
    plan = parse_fault_plan(args.inject) if args.inject else None
    settings = settings_from_args(getattr(args, "robot", None), getattr(args, "robot_sets", None))
    if args.mission:
        loaded = apply_settings(load_mission(args.mission), settings)
        robot = loaded.robot
        sim = sim_for_mission(loaded, args.seed)
        where = args.mission
    else:
        robot = apply_overrides(robot_profile("airo-5.2"), settings.params if settings else {})
        options = SimOptions(seed=args.seed, noise=NoiseOptions.model_validate(settings.noise if settings else {}))
        sim = build_sim(load_pipe(args.pipe), robot, seed=args.seed, torque_nm=args.torque_nm, options=options)
        where = args.pipe
    kwargs: dict[str, Any] = {"interface": args.interface, "channel": args.channel}
    if args.bitrate is not None:
        kwargs["bitrate"] = args.bitrate
    try:
        bus: can.BusABC = can.Bus(**kwargs)
    except (can.CanError, ValueError, ImportError, OSError, NotImplementedError) as exc:
        raise BackendError(f"cannot open CAN bus {args.interface}:{args.channel}: {exc}") from None
    if plan is not None:
        bus = FaultyBus(bus, plan)
    print(f"emulating {robot.name} on {args.interface}:{args.channel} ({where}, seed {args.seed}); Ctrl-C stops",
          file=sys.stderr)
    try:
        stats = Emulator(bus, sim, robot).run(args.duration_s)
    finally:
        bus.shutdown()
    report = {
        "stopped_by": stats.stopped_by,
        "steps": stats.steps,
        "frames_sent": stats.frames_sent,
        "commands_received": stats.commands_received,
        "watchdog_trips": stats.watchdog_trips,
        "overruns": stats.overruns,
        "rejected_frames": stats.rejected,
    }
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(
            f"emulator stopped ({stats.stopped_by}): {stats.steps} periods, {stats.frames_sent} frames sent, "
            f"{stats.commands_received} commands, {stats.watchdog_trips} watchdog trips",
            file=sys.stderr,
        )
    return 0


def run_with_emulator(args: argparse.Namespace) -> int:
    """``airo-mission run FILE --emulate``: the mission over CAN against an in-process emulator.

    The emulator wraps the simulator exactly as ``dry-run`` builds it (same
    seed), on a python-can ``virtual`` bus with a unique channel; the frame
    log lands in the run directory. Exit codes as ``run``.
    """
    from airo_mission.backends.can.sil import sil_backend
    from airo_mission.commands.dry_run import load_or_report, print_result
    from airo_mission.engine.session import execute
    from airo_mission.engine.signals import StopRequest, stop_on_signals
    from airo_mission.telemetry.run_dir import default_run_dir, make_run_dir

    if getattr(args, "backend", None) not in (None, "can"):
        raise ConfigError(f"--emulate runs the can backend against the emulator, not '{args.backend}'")
    loaded = load_or_report(args.file)
    if loaded is None:
        return 2
    seed = getattr(args, "seed", None)
    run_dir = make_run_dir(args.out if args.out is not None else default_run_dir(loaded.mission.name), loaded.mission.name)
    backend = sil_backend(loaded, run_dir=run_dir, seed=seed)
    stop = StopRequest()
    with stop_on_signals(stop):
        result = execute(loaded, backend=backend, out_dir=run_dir, seed=seed, stop=stop)
    print_result(result, args.json)
    return result.exit_code
