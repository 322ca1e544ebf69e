"""The session start with the robot: status, latched faults, fault reset, sensor streams, before any motion.

A run on the robot (or on a cross-process emulator) begins here, on a bus of
its own that sends nothing but (at most) one FaultReset: :func:`probe_robot`
opens the link, reads RobotStatus, lets ``decide`` say whether to clear the
clearable latched faults (the operator's answer, or ``--clear-faults``),
sends the reset, then listens for half a second and checks that every
robot→host stream is alive at its DBC rate and in range. The run's own
backend then opens and refuses a robot that still has latched faults
(:meth:`CanBackend.open`). Why a probe of its own and not the run's backend:
a refused start leaves no run directory and no frame log behind.
docs/can-protocol.md, "Session start", is the contract.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from airo_mission.backends.base import FaultFlag
from airo_mission.backends.can.backend import CanBackend
from airo_mission.backends.can.protocol import STATUS_ID
from airo_mission.backends.can.state import STREAM_NAMES, RobotStatus
from airo_mission.backends.fault_text import advise_faults, describe_faults, fault_names
from airo_mission.errors import BackendError

__all__ = ["StreamCheck", "RobotCheck", "probe_robot", "FIRMWARE_STATES", "LISTEN_S"]

#: RobotStatus.FirmwareState's values (the DBC's VAL_ table)
FIRMWARE_STATES = {0: "BOOT", 1: "READY", 2: "RUNNING", 3: "BRAKED", 4: "FAULT"}
#: how long the stream check listens (ten JointState periods)
LISTEN_S = 0.5
#: a stream is alive when at least this share of its DBC rate arrived while listening
MIN_RATE_SHARE = 0.5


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

    @property
    def ok(self) -> bool:
        """No latched fault left and every stream alive and in range: motion may start."""
        return not self.still_latched and all(s.problem is None for s in self.streams)

    def problems(self) -> list[str]:
        """Why motion may not start, one line each, with the advice."""
        out = [f"latched fault {line}" for line in advise_faults(self.still_latched)]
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


def probe_robot(
    backend: CanBackend,
    decide: Callable[[FaultFlag, FaultFlag], bool],
    *,
    listen_s: float = LISTEN_S,
) -> RobotCheck:
    """Open ``backend`` (a probe: ``refuse_latched=False``, no run directory), check the robot, close it.

    ``decide(latched, clearable)`` is asked only when faults are latched;
    True sends one FaultReset for the clearable ones (a cause still present
    is left latched and reported). BackendError when nobody answers.
    """
    backend.refuse_latched = False
    backend.open()
    try:
        status = backend.status
        if status is None:
            raise BackendError("the robot sent no RobotStatus")
        check = RobotCheck(status, status.faults, protocol=str(backend.protocol.database.version or ""))
        check.still_latched = status.faults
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
