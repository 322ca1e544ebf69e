"""The ``replay`` backend: a CAN run's frame log fed back through the engine, offline.

The live ``can`` backend logs received frames when a tick takes them in and
each command when it goes out, so in the log every HostCommand frame closes
one host tick. Replaying runs the same checks (:mod:`..can.checks`) and the
same state assembly (:mod:`..can.state`) over the logged robot→host frames
and yields, at each logged command, the :class:`SensorFrame` the live host
read at that tick: a run replayed with the same detector reproduces its
detections exactly, and a changed detector or threshold can be tried on the
recorded data. Staleness is judged on the log's timestamps (the command's
send time against the frames' receive times), so a live SensorFault replays
as one.

Commands sent to this backend are ignored (kept in ``commands``): the robot
did what it did. Not modelled: anything past the end of the log (reading
past it raises :class:`BackendError`), the robot's reaction to commands that
differ from the logged ones. A logged HostCommand frame goes through the
same checks as a live frame (length before decoding, CRC, counter); a damaged
one is counted in ``command_checker.stats`` and closes no tick; a log without
a single valid one is a :class:`BackendError`.
"""

from __future__ import annotations

from pathlib import Path

from airo_mission.backends.base import Backend, BackendContext, Command, SensorFrame
from airo_mission.backends.can.checks import FrameChecker
from airo_mission.backends.can.framelog import find_log, read_frames
from airo_mission.backends.can.protocol import (
    COMMAND_ID,
    ROBOT_TO_HOST_IDS,
    STATUS_ID,
    Protocol,
    command_from_signals,
)
from airo_mission.backends.can.state import StateAssembler
from airo_mission.errors import BackendError, SensorFault
from airo_mission.mission.model import ReplayOptions

__all__ = ["ReplayBackend", "ReplayTick", "MAX_LOG_BYTES"]

MAX_LOG_BYTES = 256 << 20
"""Largest frame log a replay reads (a run logs about 1.4 kB/s of BLF: the cap is ~2 days)."""

ReplayTick = SensorFrame | SensorFault
"""What one logged host tick read: a frame, or the fault the read raised."""


class ReplayBackend(Backend):
    """Yields the logged robot→host state once per logged host tick, as fast as the CPU allows."""

    #: the mission's ``backend: {replay: ...}`` options (validated through the registry)
    Options = ReplayOptions

    simulated_time = True
    #: The frames were recorded from the robot's analog potentiometers (as for CanBackend).
    noisy_sensors = True

    def __init__(
        self,
        log_path: str | Path,
        *,
        sensor_timeout_s: float = 0.2,
        period_s: float = 0.05,
        protocol: Protocol | None = None,
    ) -> None:
        self.log_path = find_log(log_path)
        self.sensor_timeout_s = sensor_timeout_s
        self.period_s = period_s
        self.protocol = protocol or Protocol()
        self.checker = FrameChecker(
            self.protocol, ROBOT_TO_HOST_IDS, ignore_ids={COMMAND_ID}, log_first=0, log_every=10**9
        )
        # Logged commands are checked like live frames (length, CRC, counter) before any decode.
        self.command_checker = FrameChecker(self.protocol, {COMMAND_ID}, log_first=0, log_every=10**9)
        self.ticks: list[ReplayTick] = []
        self.logged_commands: list[Command] = []
        self.commands: list[Command] = []
        self._index = 0
        self._opened = False
        self._loaded = False

    @classmethod
    def from_context(cls, ctx: BackendContext) -> ReplayBackend:
        options = ctx.options
        if not isinstance(options, ReplayOptions):
            raise BackendError("the replay backend needs backend: {replay: {log_path: ...}}")
        # A relative log_path is taken from the working directory.
        backend = cls(options.log_path, sensor_timeout_s=ctx.mission.safety.sensor_timeout_s)
        backend.load()  # a log that cannot be replayed is refused before any run starts (exit 2)
        return backend

    def open(self) -> None:
        self.load()
        self._opened = True

    def load(self) -> None:
        """Read and check the whole log now (idempotent); BackendError when it holds no replayable tick.

        Called before a run is started (by ``from_context`` and the ``replay``
        command), so an empty, truncated, random or header-only log, or
        candump text with no valid HostCommand frame, is one line and exit 2
        (the command line's rule for bad input), not a faulted run.
        """
        if self._loaded:
            return
        self.ticks, self.logged_commands = [], []
        try:
            size_bytes = self.log_path.stat().st_size
        except OSError as exc:
            raise BackendError(f"{self.log_path}: cannot read the frame log: {exc.strerror}") from None
        if size_bytes > MAX_LOG_BYTES:
            raise BackendError(
                f"{self.log_path}: frame log is {size_bytes} bytes, larger than the replay cap of "
                f"{MAX_LOG_BYTES} bytes"
            )
        state = StateAssembler(self.period_s, self.sensor_timeout_s, self.protocol.cycle_time_s(STATUS_ID))
        for msg in read_frames(self.log_path):
            fid = msg.arbitration_id
            if msg.is_rx:
                state.apply(self.checker.check(msg), msg.timestamp)
            elif fid == COMMAND_ID and not msg.is_extended_id:
                checked = self.command_checker.check(msg)
                if not checked.ok or checked.signals is None:
                    continue  # a damaged command frame: counted in command_checker.stats, no tick
                try:
                    self.ticks.append(state.snapshot(msg.timestamp))
                except SensorFault as fault:
                    self.ticks.append(fault)
                self.logged_commands.append(command_from_signals(checked.signals))
        if not self.ticks:
            bad = self.command_checker.stats.rejected
            detail = f" ({bad} damaged HostCommand frame(s) skipped)" if bad else ""
            raise BackendError(f"{self.log_path}: no host ticks in the log (no valid HostCommand frames){detail}")
        self._loaded = True

    def read(self) -> SensorFrame:
        if not self._opened:
            raise BackendError("replay backend is not open")
        if self._index >= len(self.ticks):
            raise BackendError(f"replay log ended after {len(self.ticks)} ticks")
        tick = self.ticks[self._index]
        self._index += 1
        if isinstance(tick, SensorFault):
            raise type(tick)(str(tick))  # the live run's kind (a StaleSensorError stays one)
        return tick

    def send(self, command: Command) -> None:
        self.commands.append(command)

    def safe_stop(self) -> None:
        """Nothing to stop: the run is over."""

    def close(self) -> None:
        self._opened = False
