"""``airo-mission run FILE [--backend NAME] [--emulate] [--resume RUN_DIR] [--out DIR] [--json]``.

The backend is the mission's ``backend:`` unless ``--backend`` names another
one (any registered backend, plugins included). Hardware backends run on the
wall clock's drift-free 50 ms schedule. ``--emulate`` (CAN only) starts the
robot emulator on an in-process python-can ``virtual`` bus beside the engine:
the whole CAN path in one command, like a flight stack's software in the
loop. ``--resume RUN_DIR`` continues a stopped run from its checkpoint into
the same directory (docs/engine.md, "Checkpoint and resume"). Exit codes as
``dry-run``.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Any

from airo_mission.backends.base import Backend
from airo_mission.calibration.settings import (
    add_robot_arguments,
    apply_settings,
    settings_from_args,
)
from airo_mission.commands.dry_run import EXIT_INVALID, add_common_arguments, run_mission_command
from airo_mission.errors import ConfigError
from airo_mission.mission.loader import LoadedMission

__all__ = ["register", "run", "emulated_can_backend"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "run",
        help="run a mission on its backend (or --backend NAME)",
        description=(
            "Run the mission on the backend it names (sim, can, replay or a plugin), or the one given "
            "with --backend. Exit 0 completed, 1 aborted, 2 invalid input, 3 fault, 130/143 interrupted."
        ),
    )
    add_common_arguments(p)
    p.add_argument("--backend", metavar="NAME", help="backend to use instead of the mission's")
    p.add_argument(
        "--emulate",
        action="store_true",
        help="with the can backend: run the robot emulator on an in-process virtual CAN bus",
    )
    p.add_argument(
        "--resume",
        type=Path,
        metavar="RUN_DIR",
        help="continue the stopped run in RUN_DIR from its last checkpoint (same mission file)",
    )
    p.add_argument(
        "--yes", action="store_true",
        help="on a real robot: start after the pre-run check without waiting for Enter (needed without a terminal)",
    )
    p.add_argument(
        "--clear-faults", action="store_true",
        help="on a real robot: clear the robot's latched faults whose cause is gone, without asking",
    )
    add_robot_arguments(p)  # the emulated robot's parameters and noise (with --emulate)
    p.set_defaults(func=run)


def emulated_can_backend(loaded: LoadedMission, run_dir: Path, resume: Path | None = None) -> Backend:
    """The CAN backend with its emulator (same simulator and seed as the mission's dry-run).

    Resuming, the emulator's simulator is first re-driven silently to the
    checkpoint (as a resumed sim run is), so the emulated robot is where the
    checkpoint's step begins and its odometry goes on from there.
    """
    from airo_mission.backends.can.sil import SilCanBackend, sil_backend

    if resume is None:
        return sil_backend(loaded, run_dir=run_dir)
    from airo_mission.backends.base import BackendContext
    from airo_mission.backends.sim.backend import SimBackend
    from airo_mission.engine.catch_up import catch_up
    from airo_mission.engine.resume import prepare_resume
    from airo_mission.engine.session import backend_options

    point = prepare_resume(resume, loaded)
    options = backend_options(loaded, "sim")
    sim = SimBackend.from_context(BackendContext(loaded.mission, loaded.pipe, loaded.robot, options))
    catch_up(loaded, sim, point, by_progress=True)  # the record was made in real time (engine/catch_up.py)
    return SilCanBackend(
        loaded.robot, sim, sensor_timeout_s=loaded.mission.safety.sensor_timeout_s, run_dir=run_dir
    )


#: What the run record calls a CAN run against the in-process emulator (``--backend can --emulate``).
EMULATED_CAN = "can-emulated"


def _backend_flags(recorded: str) -> list[str] | None:
    """The ``run`` flags that build the backend a run record names (None when no registered backend does)."""
    if recorded == EMULATED_CAN:
        return ["--backend", "can", "--emulate"]
    from airo_mission.registry import BACKENDS, Registry

    return ["--backend", recorded] if recorded in Registry(BACKENDS, "backend") else None


def check_resume_backend(args: argparse.Namespace, loaded: LoadedMission, resume: Path, emulate: bool) -> None:
    """ConfigError with the exact command line when ``--resume`` would use another backend than the run's."""
    from airo_mission.bounded_io import read_json

    path = Path(resume) / "checkpoint.json"
    if not path.is_file():
        return  # the engine's resume check says what is missing
    doc = read_json(path)
    made_with = doc.get("backend") if isinstance(doc, dict) else None
    if not isinstance(made_with, str):
        return
    wanted = EMULATED_CAN if emulate else (args.backend or loaded.mission.backend.name)
    flags = _backend_flags(made_with)
    if made_with != wanted and flags is not None:
        command = shlex.join(["airo-mission", "run", str(args.file), "--resume", str(resume), *flags])
        raise ConfigError(
            f"--resume {resume}: the run was made with the {made_with} backend, not {wanted}; resume it with: {command}"
        )


def _error(message: str) -> int:
    print(f"airo-mission run: error: {message}", file=sys.stderr)
    return EXIT_INVALID


def _pre_run(args: argparse.Namespace, loaded: LoadedMission | None, resume: Path | None) -> int | None:
    """The pre-run check on a backend that drives hardware; None to go on, else the exit code.

    A simulated backend (``sim``, ``replay``, ``--emulate``'s in-process robot)
    starts as a dry-run does, without a check.
    """
    from airo_mission.commands.dry_run import load_or_report
    from airo_mission.engine.session import backend_options
    from airo_mission.operator.prerun import PreRun, PreRunRefused, pre_run_check
    from airo_mission.registry import BACKENDS, Registry

    loaded = loaded or load_or_report(args.file)
    if loaded is None:
        return EXIT_INVALID
    name = args.backend or loaded.mission.backend.name
    registry = Registry(BACKENDS, "backend")
    if name not in registry:
        return None  # the session says which backends there are
    cls = registry.get(name)
    if getattr(cls, "simulated_time", True):
        return None
    options = backend_options(loaded, name, registry)
    cls.check_options(options)  # no usable bus: the one-line ConfigError, before the check
    check = PreRun(loaded, name, cls, options, yes=bool(getattr(args, "yes", False)),
                   clear_faults=bool(getattr(args, "clear_faults", False)), resume=resume)
    try:
        pre_run_check(check)
    except PreRunRefused as exc:
        print(exc, file=sys.stderr)
        return exc.exit_code
    return None


def run(args: argparse.Namespace) -> int:
    resume: Path | None = getattr(args, "resume", None)
    emulate = bool(getattr(args, "emulate", False))
    if resume is not None and args.out is not None:
        return _error("--resume RUN_DIR continues in RUN_DIR; --out cannot be given with it")
    if emulate and args.backend != "can":
        return _error("--emulate runs the robot emulator for the can backend; give --backend can with it")
    robot_file, robot_sets = getattr(args, "robot", None), getattr(args, "robot_sets", None)
    if not emulate and (robot_file is not None or robot_sets):
        return _error("--robot and --set configure the emulated robot; give them with --backend can --emulate "
                      "(or use dry-run)")
    from airo_mission.commands.dry_run import load_or_report

    loaded: LoadedMission | None = None
    if resume is not None:
        loaded = load_or_report(args.file)
        if loaded is None:
            return EXIT_INVALID
        check_resume_backend(args, loaded, resume, emulate)
    if not emulate:
        refused = _pre_run(args, loaded, resume)
        if refused is not None:
            return refused
        return run_mission_command(args, backend_name=args.backend, seed=None, resume=resume)
    settings = settings_from_args(robot_file, robot_sets)
    # the summary's seed is the simulator's, as in the dry-run of the same mission
    from airo_mission.engine.session import backend_options

    loaded = loaded or load_or_report(args.file)
    if loaded is None:
        return EXIT_INVALID
    seed = int(backend_options(loaded, "sim").seed)
    return run_mission_command(
        args,
        backend_name="can",
        backend_label=EMULATED_CAN,
        seed=seed,
        resume=resume,
        make_backend=lambda loaded, run_dir: emulated_can_backend(loaded, run_dir, resume),
        prepare=lambda loaded: apply_settings(loaded, settings),
    )
