"""The pre-run check of ``airo-mission run`` on a real backend: what the operator confirms before the wheels move.

On a backend that drives hardware (``simulated_time = False``, not the
in-process ``--emulate``), ``run`` first shows a short checklist on stderr —
mission, backend, the robot's status and latched faults in words, every
sensor stream, supply, the position and the pipe's chainage datum — and
waits for Enter (``--yes`` starts without waiting). Latched faults are
cleared only when the operator says so at the prompt or with
``--clear-faults`` (CAN: :mod:`airo_mission.backends.can.session`).

Decisions (docs/operating.md, "Starting a run on the robot"):

- stdin not a terminal and no ``--yes``: refused before anything is opened,
  one line, exit 2 (a script must say it means to move the robot);
- a fault that stays latched, or a stream that is dead or out of range:
  refused with the reasons, exit 3 (a fault; nothing was sent but the reset);
- Ctrl-C or end of input at a prompt: cancelled, exit 130, nothing moved.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from airo_mission.backends.base import FaultFlag
from airo_mission.exit_codes import ExitCode
from airo_mission.mission.loader import LoadedMission
from airo_mission.printable import printable

__all__ = ["PreRun", "PreRunRefused", "pre_run_check", "EXIT_REFUSED", "EXIT_FAULT", "EXIT_CANCELLED"]

EXIT_REFUSED = ExitCode.INVALID
EXIT_FAULT = ExitCode.FAULT
EXIT_CANCELLED = ExitCode.SIGINT


class PreRunRefused(Exception):
    """The run does not start: the message (one or more lines) and the exit code."""

    def __init__(self, message: str, exit_code: int) -> None:
        super().__init__(message)
        self.exit_code = exit_code


@dataclass
class PreRun:
    """Inputs of the check: the mission, the backend's name and class, the flags."""

    loaded: LoadedMission
    backend_name: str
    backend_cls: Any
    options: Any
    yes: bool = False
    clear_faults: bool = False
    resume: Path | None = None
    stdin: TextIO = field(default_factory=lambda: sys.stdin)
    out: TextIO = field(default_factory=lambda: sys.stderr)
    lines: list[str] = field(default_factory=list)

    @property
    def interactive(self) -> bool:
        try:
            return bool(self.stdin.isatty())
        except (AttributeError, ValueError):
            return False

    def ask(self, prompt: str) -> str:
        """One answer from the operator; Ctrl-C or end of input cancel the run."""
        print(prompt, end="", file=self.out, flush=True)
        try:
            answer = self.stdin.readline()
        except KeyboardInterrupt:
            answer = ""
        if not answer:
            raise PreRunRefused("airo-mission run: cancelled at the pre-run check; nothing moved", EXIT_CANCELLED)
        return answer.strip().lower()


def _datum_line(loaded: LoadedMission) -> str | None:
    datum = getattr(loaded.pipe, "datum", None) if loaded.pipe is not None else None
    if datum is None:
        return None
    if hasattr(datum, "model_dump"):
        datum = ", ".join(f"{k} {v}" for k, v in datum.model_dump().items() if v not in (None, ""))
    return printable(str(datum))


def _can_lines(check: PreRun, decide: Callable[[FaultFlag, FaultFlag], bool]) -> list[str]:
    """Probe the robot over CAN: status, faults (cleared if the operator agrees), streams; refuse when not ok."""
    from airo_mission.backends.can.backend import CanBackend
    from airo_mission.backends.can.session import probe_robot
    from airo_mission.errors import BackendError

    mission = check.loaded.mission
    probe = CanBackend(check.loaded.robot, check.options, sensor_timeout_s=mission.safety.sensor_timeout_s,
                       refuse_latched=False)
    try:
        found = probe_robot(probe, decide)
    except BackendError as exc:
        raise PreRunRefused(f"airo-mission run: the robot does not answer: {exc}", EXIT_FAULT) from None
    if not found.ok:
        reasons = "\n".join(f"  {printable(p)}" for p in found.problems())
        hint = "" if check.clear_faults or check.interactive else " (give --clear-faults to clear what can be cleared)"
        raise PreRunRefused(f"airo-mission run: the robot is not ready; nothing moved{hint}:\n{reasons}", EXIT_FAULT)
    bus = ", ".join(f"{k} {v}" for k in ("interface", "channel") if (v := getattr(check.options, k, None)))
    return [
        f"  backend   ROBOT: can ({printable(bus or 'python-can configuration')}), protocol {printable(found.protocol)}",
        f"  robot     {found.status_line()}",
        "  streams   " + "; ".join(s.line() for s in found.streams),
    ]


def _decide(check: PreRun) -> Callable[[FaultFlag, FaultFlag], bool]:
    from airo_mission.backends.fault_text import advise_faults, fault_names

    def decide(latched: FaultFlag, clearable: FaultFlag) -> bool:
        if not check.clear_faults and not check.interactive:
            return False  # the refusal lists them, with the advice
        print("airo-mission run: the robot reports latched faults:", file=check.out)
        for line in advise_faults(latched):
            print(f"  {line}", file=check.out)
        if check.clear_faults:
            print(f"  clearing {', '.join(fault_names(clearable))} (--clear-faults)", file=check.out)
            return True
        return check.ask(f"Clear {', '.join(fault_names(clearable))} now? [y/N] ") in ("y", "yes")

    return decide


def pre_run_check(check: PreRun) -> None:
    """Show the checklist and wait for Enter (or ``--yes``); PreRunRefused when the run must not start."""
    if not check.yes and not check.interactive:
        raise PreRunRefused(
            "airo-mission run: error: the robot moves when the run starts and stdin is not a terminal; "
            "give --yes to start without confirming (and --clear-faults to clear latched faults)",
            EXIT_REFUSED,
        )
    loaded = check.loaded
    from airo_mission.backends.can.backend import CanBackend

    lines = [f"  mission   {printable(loaded.mission.name)} ({printable(loaded.path)}), {len(loaded.mission.steps)} step(s)"]
    if isinstance(check.backend_cls, type) and issubclass(check.backend_cls, CanBackend):
        lines += _can_lines(check, _decide(check))
    else:
        lines.append(f"  backend   ROBOT: {printable(check.backend_name)} (no session protocol: check the robot by eye)")
    datum = _datum_line(loaded)
    lines.append(f"  chainage  datum {datum}" if datum else "  chainage  the pipe file has no datum: chainage from the entry")
    if check.resume is not None:
        lines.append(f"  resume    {printable(check.resume)} from its last checkpoint")
    check.lines = lines
    print("airo-mission run: pre-run check", file=check.out)
    for line in lines:
        print(line, file=check.out)
    if check.yes:
        print("  starting (--yes)", file=check.out, flush=True)
        return
    check.ask("Press Enter to start the robot (Ctrl-C to cancel): ")
