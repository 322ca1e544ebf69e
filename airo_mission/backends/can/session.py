"""The session start with the robot: status, latched faults, fault reset, sensor streams, before any motion.

A run on the robot (or on a cross-process emulator) begins here, on a bus of
its own that sends nothing but FaultReset frames (one, re-sent until confirmed): :func:`probe_robot`
opens the link, reads RobotStatus — a robot still RUNNING follows a host
session that just ended (its watchdog has not braked it yet) or another
host, so it waits for the robot to brake first — lets ``decide`` say whether
to clear the clearable latched faults (the operator's answer, or
``--clear-faults``), sends the reset, then listens for half a second and
checks that every robot→host stream is alive at its DBC rate and in range. The run's own
backend then opens and refuses a robot that still has latched faults
(:meth:`CanBackend.open`). Why a probe of its own and not the run's backend:
a refused start leaves no run directory and no frame log behind.
docs/can-protocol.md, "Session start", is the contract.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from airo_mission.backends.base import FaultFlag
from airo_mission.backends.can.backend import CanBackend
from airo_mission.backends.can.protocol import STATUS_ID
from airo_mission.backends.can.state import STREAM_NAMES, RobotStatus
from airo_mission.backends.fault_text import advise_faults, describe_faults, fault_names
from airo_mission.errors import BackendError

__all__ = ["StreamCheck", "RobotCheck", "probe_robot", "FIRMWARE_STATES", "LISTEN_S", "BRAKE_WAIT_S"]

#: RobotStatus.FirmwareState's values (the DBC's VAL_ table)
FIRMWARE_STATES = {0: "BOOT", 1: "READY", 2: "RUNNING", 3: "BRAKED", 4: "FAULT"}
#: how long the stream check listens (ten JointState periods)
LISTEN_S = 0.5
#: a stream is alive when at least this share of its DBC rate arrived while listening
MIN_RATE_SHARE = 0.5
#: RobotStatus.FirmwareState of a robot that follows host commands
RUNNING = 2
#: how long the session start waits for a RUNNING robot to brake: its watchdog brakes it 0.2 s after the last
#: host's last command; generous for a loaded host and for a robot (emulator) with a longer watchdog
BRAKE_WAIT_S = 5.0


@dataclass(frozen=True)
class StreamCheck:
    """One robot→host message over the listening window."""

    name: str
    frames: int
    expected: int
    rate_hz: float
    problem: str | None

    def line(self) -> str:
        state = "ok" if self.problem is None else self.problem
        return f"{self.name} {self.rate_hz:.0f} Hz ({self.frames} of {self.expected} frames): {state}"


@dataclass
class RobotCheck:
    """What the session start found, and what it cleared."""

    status: RobotStatus
    latched_before: FaultFlag
    cleared: FaultFlag = FaultFlag.NONE
    still_latched: FaultFlag = FaultFlag.NONE
    streams: list[StreamCheck] = field(default_factory=list)
    protocol: str = ""
    #: the robot was still RUNNING (following some host's commands) after BRAKE_WAIT_S
    still_running: bool = False

    @property
    def ok(self) -> bool:
        """Not following another host, no latched fault left, every stream alive and in range: motion may start."""
        return not self.still_running and not self.still_latched and all(s.problem is None for s in self.streams)

    def problems(self) -> list[str]:
        """Why motion may not start, one line each, with the advice."""
        out = []
        if self.still_running:
            out.append(f"the robot is RUNNING: it still follows another host's commands (its watchdog did not brake "
                       f"it within {BRAKE_WAIT_S:g} s); stop that host first")
        out += [f"latched fault {line}" for line in advise_faults(self.still_latched)]
        out += [f"stream {s.line()}" for s in self.streams if s.problem is not None]
        return out

    def status_line(self) -> str:
        state = FIRMWARE_STATES.get(self.status.firmware_state, f"state {self.status.firmware_state}")
        latched = "none" if not self.still_latched else ", ".join(fault_names(self.still_latched))
        cleared = f" (cleared: {', '.join(fault_names(self.cleared))})" if self.cleared else ""
        return f"{state}, faults latched: {latched}{cleared}, supply {self.status.supply_v:.1f} V"


def _streams(backend: CanBackend, before: dict[int, int], listen_s: float) -> list[StreamCheck]:
    out = []
    state = backend.state
    for fid, name in STREAM_NAMES.items():
        cycle_s = backend.protocol.cycle_time_s(fid)
        expected = max(1, int(listen_s / cycle_s))
        frames = state.valid_frames[fid] - before.get(fid, 0)
        problem = None
        if frames < MIN_RATE_SHARE * expected:
            why = state.last_rejection.get(fid)
            problem = f"only {frames} valid frames, expected {expected}" + (f" (last rejected: {why})" if why else "")
        out.append(StreamCheck(name, frames, expected, 1.0 / cycle_s, problem))
    return out


def _braked(backend: CanBackend, wait_s: float) -> RobotStatus | None:
    """The newest RobotStatus once the robot no longer follows a host (or after ``wait_s``), sending nothing.

    Every session ends with the host going quiet and the robot's watchdog
    braking it (WATCHDOG latched); a session start that looked before that
    would see no fault, then the watchdog would trip while it listens or just
    before the run's first command, and the run would be refused.
    """
    deadline = time.monotonic() + wait_s
    status = backend.status
    while status is not None and status.firmware_state == RUNNING and time.monotonic() < deadline:
        backend.listen(0.02)
        status = backend.status
    return status


def probe_robot(
    backend: CanBackend,
    decide: Callable[[FaultFlag, FaultFlag], bool],
    *,
    listen_s: float = LISTEN_S,
    brake_wait_s: float = BRAKE_WAIT_S,
) -> RobotCheck:
    """Open ``backend`` (a probe: ``refuse_latched=False``, no run directory), check the robot, close it.

    A robot still RUNNING is waited for (``brake_wait_s``) until its
    watchdog brakes it, and reported if it does not (``still_running``).
    ``decide(latched, clearable)`` is asked only when faults are latched;
    True sends a FaultReset for the clearable ones (a cause still present
    is left latched and reported). BackendError when nobody answers.
    """
    backend.refuse_latched = False
    backend.open()
    try:
        status = _braked(backend, brake_wait_s)
        if status is None:
            raise BackendError("the robot sent no RobotStatus")
        check = RobotCheck(status, status.faults, protocol=str(backend.protocol.database.version or ""))
        check.still_latched = status.faults
        if status.firmware_state == RUNNING:
            check.still_running = True
            return check  # nothing sent to a robot another host drives
        if status.faults:
            clearable = status.faults & ~status.active
            if clearable and decide(status.faults, clearable):
                check.still_latched = backend.reset_faults(clearable)
                check.cleared = status.faults & ~check.still_latched
        before = dict(backend.state.valid_frames)
        backend.listen(listen_s)
        check.streams = _streams(backend, before, listen_s)
        newest = backend.status
        if newest is not None and backend.state.last_rx_time(STATUS_ID) is not None:
            check.status = newest
            check.still_latched = newest.faults
        return check
    finally:
        backend.close()


def describe(flags: FaultFlag) -> str:
    """The faults in words (re-exported for the command line)."""
    return describe_faults(flags)
