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

Ticks follow the log's clock, not only its commands (issue 29 item 3): where
no HostCommand was logged for more than 2.5 host periods, the replay closes
the missing ticks itself on the period grid, from the robot frames logged
until then. A stretch of the log without host commands but with robot frames
(the logger lost the host's side) then replays as the robot moved, not as
one jump (which invented a stall); a stretch with no frames at all replays
as what the live host would have read: the last state, then, past
``sensor_timeout_s``, a stale-sensor fault naming the gap. Each stretch is a
:class:`LogGap` in ``gaps`` (the ``replay`` command prints them), and the
robot's time follows the receive times where the 4-bit alive counter wrapped
(:meth:`StateAssembler.apply`), so times after a gap are not shifted.

Commands sent to this backend are ignored (kept in ``commands``): the robot
did what it did. Not modelled: anything past the end of the log (reading
past it raises :class:`BackendError`), the robot's reaction to commands that
differ from the logged ones. A logged HostCommand frame goes through the
same checks as a live frame (length before decoding, CRC, counter); a damaged
one is counted in ``command_checker.stats`` and closes no tick; a log without
a single valid one is a :class:`BackendError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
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

__all__ = ["ReplayBackend", "ReplayTick", "LogGap", "MAX_LOG_BYTES", "GAP_PERIODS"]

MAX_LOG_BYTES = 256 << 20
"""Largest frame log a replay reads (a run logs about 1.4 kB/s of BLF: the cap is ~2 days)."""

ReplayTick = SensorFrame | SensorFault
"""What one logged host tick read: a frame, or the fault the read raised."""

GAP_PERIODS = 2.5
"""A tick is missing when no HostCommand came for more than this many host periods.

One late tick (a live overrun: the command 1.6 periods after the last, the
next on the grid again) is not a gap, so a replay of such a run still has
the live run's ticks; a gap is a hole of at least two ticks."""


MAX_STALE_TICKS = 100
"""Stale ticks closed one by one in a gap (5 s at 20 Hz, 25 sensor timeouts); past them the grid jumps.

The engine faults at a gap's first stale tick, so the rest only has to be
counted: a log whose clock jumps by days (a fuzz input did) would otherwise
close millions of ticks and exhaust memory."""


@dataclass(frozen=True, slots=True)
class LogGap:
    """A stretch of the log where the replay closed host ticks that no logged command closed."""

    start_s: float  # the last logged host tick before the gap, from the log's first tick [s]
    end_s: float  # the next logged host tick (or the log's last frame) [s]
    missing_ticks: int  # ticks the replay closed on the period grid
    robot_frames: int  # robot→host frames logged inside the gap (0: the log has nothing there)
    fault: bool  # the sensors went stale inside it (longer than sensor_timeout_s without frames)

    def describe(self) -> str:
        what = (f"no host commands logged, {self.robot_frames} robot frame(s)" if self.robot_frames
                else "no frames logged at all")
        verdict = "replayed as a stale-sensor fault" if self.fault else f"{self.missing_ticks} tick(s) closed on the log's clock"
        return (f"log gap of {self.end_s - self.start_s:.3f} s from t={self.start_s:.3f} s to t={self.end_s:.3f} s "
                f"({what}): {verdict}")


class _TickCloser:
    """Closes host ticks on the log's clock while the log is read in time order.

    A grid point (one period after the last closed tick) that passes with no
    logged command gets a provisional tick: the state as it was then, before
    any later frame is taken in. Those become ticks once the hole is longer
    than GAP_PERIODS (a gap); a logged command within GAP_PERIODS drops them
    (a late tick, which read what came until it).
    """

    def __init__(self, state: StateAssembler, period_s: float) -> None:
        self.state = state
        self.period_s = period_s
        self.ticks: list[ReplayTick] = []
        self.gaps: list[LogGap] = []
        self.t0: float | None = None
        self._last_s: float | None = None  # time of the last closed tick
        self._logged_ticks = 0  # ticks up to the last logged command (what finish() keeps)
        self._provisional: list[tuple[float, ReplayTick, int]] = []  # (time, tick, robot frames before it)
        self._gap: list[float] | None = None  # [start, missing ticks, robot frames, fault] while in a gap
        self._pending_rx = 0  # robot frames since the last closed or provisional tick
        self._stale = 0  # consecutive stale ticks closed in the current hole
        self._skipped = 0  # grid points of the current hole counted but not closed (MAX_STALE_TICKS)

    def _snapshot(self, now_s: float) -> ReplayTick:
        try:
            return self.state.snapshot(now_s)
        except SensorFault as fault:
            return fault

    def catch_up(self, now_s: float, *, command: bool = False) -> None:
        """Take the grid points due before ``now_s`` (before a command: more than half a period before it)."""
        if self._last_s is None:
            return
        limit_s = now_s - (0.5 * self.period_s if command else 0.0) - 1e-9
        grid_s = self._provisional[-1][0] if self._provisional else self._last_s
        while grid_s + self.period_s < limit_s:
            grid_s += self.period_s
            if self._stale >= MAX_STALE_TICKS:  # counted, not closed: to the last grid point due
                jump = math.floor((limit_s - grid_s) / self.period_s)
                grid_s += jump * self.period_s
                self._skipped += jump
            tick = self._snapshot(grid_s)
            self._stale = self._stale + 1 if isinstance(tick, SensorFault) else 0
            self._provisional.append((grid_s, tick, self._pending_rx))
            self._pending_rx = 0
        if self._gap is not None or now_s - self._last_s > GAP_PERIODS * self.period_s:
            self._commit()
        elif command:
            self._provisional.clear()  # a late tick, not a gap
            self._stale = self._skipped = 0

    def _commit(self) -> None:
        if not self._provisional:
            return
        if self._gap is None:
            assert self._last_s is not None
            self._gap = [self._last_s, 0.0, 0.0, 0.0]
        gap = self._gap
        assert self.t0 is not None
        for grid_s, tick, frames_before in self._provisional:
            if isinstance(tick, SensorFault):
                gap[3] = 1.0
                tick = type(tick)(f"{tick} (replay: a gap in the frame log since t={gap[0] - self.t0:.3f} s)")
            gap[1] += 1
            gap[2] += frames_before
            self.ticks.append(tick)
            self._last_s = grid_s
        gap[1] += self._skipped
        self._skipped = 0
        self._provisional.clear()

    def robot_frame(self) -> None:
        self._pending_rx += 1

    def command(self, now_s: float) -> None:
        """A logged HostCommand: the tick it closed."""
        if self.t0 is None:
            self.t0 = now_s
        self.catch_up(now_s, command=True)
        self._end_gap(now_s)
        self.ticks.append(self._snapshot(now_s))
        self._last_s = now_s
        self._stale = 0
        self._logged_ticks = len(self.ticks)
        self._pending_rx = 0

    def _end_gap(self, end_s: float) -> None:
        if self._gap is None:
            return
        start, missing, frames, fault = self._gap
        assert self.t0 is not None
        self.gaps.append(LogGap(round(start - self.t0, 6), round(end_s - self.t0, 6), int(missing), int(frames),
                                bool(fault)))
        self._gap = None

    def finish(self) -> None:
        """The log ended: robot frames after the last logged command (the host had stopped) close no tick."""
        del self.ticks[self._logged_ticks:]
        self._gap = None
        self._provisional.clear()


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
        #: stretches where the replay closed ticks on the log's clock (no logged command closed them)
        self.gaps: list[LogGap] = []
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
        self.ticks, self.gaps, self.logged_commands = [], [], []
        try:
            size_bytes = self.log_path.stat().st_size
        except OSError as exc:
            raise BackendError(f"{self.log_path}: cannot read the frame log: {exc.strerror}") from None
        if size_bytes > MAX_LOG_BYTES:
            raise BackendError(
                f"{self.log_path}: frame log is {size_bytes} bytes, larger than the replay cap of "
                f"{MAX_LOG_BYTES} bytes"
            )
        state = StateAssembler(self.period_s, self.sensor_timeout_s, self.protocol.cycle_time_s(STATUS_ID),
                               wraps_from_clock=True)
        closer = _TickCloser(state, self.period_s)
        for msg in read_frames(self.log_path):
            if msg.is_rx:
                closer.catch_up(msg.timestamp)  # ticks due before this frame came read what came before it
                closer.robot_frame()
                state.apply(self.checker.check(msg), msg.timestamp)
            elif msg.arbitration_id == COMMAND_ID and not msg.is_extended_id:
                checked = self.command_checker.check(msg)
                if not checked.ok or checked.signals is None:
                    continue  # a damaged command frame: counted in command_checker.stats, no tick
                closer.command(msg.timestamp)
                self.logged_commands.append(command_from_signals(checked.signals))
        closer.finish()
        self.ticks, self.gaps = closer.ticks, closer.gaps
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
