"""``airo-mission emulate --interface I --channel C [--pipe P] [--seed N] [--duration-s S]``.

The robot side of the CAN protocol in real time on any python-can bus: the
simulator's plant and firmware behind the DBC frames (see
:mod:`airo_mission.backends.can.emulator`). Runs until Ctrl-C, SIGTERM or the
duration (its report says which: ``stopped_by``); exit 0. ``--inject`` spoils
the robot's side of the link for a fault drill (:mod:`airo_mission.backends.can.faults`).
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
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
from airo_mission.output_files import json_text
from airo_mission.robot.params import apply_overrides, robot_profile
from airo_mission.values import check_seed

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
    p.add_argument("--port", type=int, help="UDP port of udp_multicast (python-can's default 43113; the mission's "
                                            "backend.can.port)")
    p.add_argument("--pipe", default="courses/A", help="pipe network: built-in course or pipe file (default courses/A)")
    p.add_argument(
        "--mission",
        metavar="FILE",
        help="build the simulator as dry-run does for this mission (its pipe, robot, torque); overrides --pipe",
    )
    p.add_argument("--seed", type=int, default=0, help="simulator seed in [0, 2**63) (default 0)")
    p.add_argument("--torque-nm", type=float, default=-1.0, help="the firmware's control torque (default -1.0)")
    p.add_argument("--duration-s", type=float, help="stop after this many seconds")
    p.add_argument("--inject", metavar="SPEC", help="fault drill, e.g. drop_rate=0.1,delay_s=0.02")
    p.add_argument("--json", action="store_true", help="print the emulator's statistics as JSON at the end")
    add_robot_arguments(p)
    p.set_defaults(func=run)


@contextmanager
def _stop_on_signals(emulator: Emulator) -> Iterator[list[int]]:
    """Ctrl-C and SIGTERM end the loop at its next period, with its report and the bus shut.

    Whatever disposition the process was started with: a shell's background
    job starts with SIGINT ignored (Python's KeyboardInterrupt would never
    come), and SIGTERM would otherwise end it without either. The handler only
    sets the loop's flag, so a signal at any moment (even before the loop)
    stops it cleanly; the signals received are yielded. Previous handlers
    come back afterwards.
    """
    received: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield received
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        received.append(signum)
        emulator.request_stop()

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield received
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def run(args: argparse.Namespace) -> int:
    if args.duration_s is not None and args.duration_s <= 0:
        raise ConfigError("--duration-s must be positive")
    check_seed(args.seed)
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
    if args.port is not None:
        kwargs["port"] = args.port
    try:
        bus: can.BusABC = can.Bus(**kwargs)
    except (can.CanError, ValueError, ImportError, OSError, NotImplementedError) as exc:
        raise BackendError(f"cannot open CAN bus {args.interface}:{args.channel}: {exc}") from None
    if plan is not None:
        bus = FaultyBus(bus, plan)
    try:
        emulator = Emulator(bus, sim, robot)
        with _stop_on_signals(emulator) as received:
            # the banner (tests and scripts wait for it) only once a signal would stop the loop cleanly
            print(f"emulating {robot.name} on {args.interface}:{args.channel} ({where}, seed {args.seed}); "
                  "Ctrl-C stops", file=sys.stderr, flush=True)
            stats = emulator.run(args.duration_s)
    finally:
        bus.shutdown()
    if received:
        stats.stopped_by = "sigterm" if received[0] == signal.SIGTERM else "interrupt"
    report = {
        "stopped_by": stats.stopped_by,
        "steps": stats.steps,
        "frames_sent": stats.frames_sent,
        "commands_received": stats.commands_received,
        "watchdog_trips": stats.watchdog_trips,
        "fault_resets": stats.fault_resets,
        "faults_cleared": stats.faults_cleared,
        "overruns": stats.overruns,
        "rejected_frames": stats.rejected,
    }
    if args.json:
        print(json_text(report))
    else:
        print(
            f"emulator stopped ({stats.stopped_by}): {stats.steps} periods, {stats.frames_sent} frames sent, "
            f"{stats.commands_received} commands, {stats.watchdog_trips} watchdog trips",
            file=sys.stderr,
        )
    return 0


