"""The ``can`` backend: the real robot (or its emulator) over any python-can bus.

Bus settings come from the mission (``backend: {can: {interface, channel,
bitrate}}``); whatever is absent comes from python-can's own configuration
(``can.rc``, ``CAN_INTERFACE``/``CAN_CHANNEL``/``CAN_BITRATE``, ``~/can.conf``
...) through ``can.Bus()``. A :class:`can.Notifier` thread receives; every
frame is checked there (:mod:`.checks`) and queued; each ``read()`` takes the
queue in, logs those frames, updates the newest state and returns it as a
:class:`SensorFrame` (so the frame log's order is the order the host used
them, which makes replays exact). Data older than
``safety.sensor_timeout_s`` raises :class:`SensorFault`. ``send()`` puts one
HostCommand frame on the bus per tick.

Not modelled / not done here: bus-off recovery (a bus that fails to send
three times in a row raises :class:`BackendError`), CAN FD, time
synchronisation with the robot (``t_s`` is the robot's tick count times the
period).
"""

from __future__ import annotations

import collections
import json
import logging
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import can

from airo_mission.backends.base import (
    BRAKE,
    Backend,
    BackendContext,
    Command,
    FaultFlag,
    SensorFrame,
)
from airo_mission.backends.can.checks import CheckResult, FrameChecker
from airo_mission.backends.can.framelog import LOG_NAME, FrameLog
from airo_mission.backends.can.protocol import (
    COMMAND_ID,
    FAULT_RESET_ID,
    ROBOT_TO_HOST_IDS,
    STATUS_ID,
    AliveCounter,
    Protocol,
    command_signals,
)
from airo_mission.backends.can.state import STREAM_NAMES, RobotStatus, StateAssembler
from airo_mission.backends.fault_text import describe_faults
from airo_mission.errors import BackendError, ConfigError
from airo_mission.mission.model import CanOptions
from airo_mission.robot.params import RobotParams

__all__ = ["CanBackend", "open_bus", "LINK_STATS_NAME"]

log = logging.getLogger("airo_mission.can")

_MAX_SEND_FAILURES = 3
LINK_STATS_NAME = "can_link.json"
#: how long reset_faults waits for a RobotStatus that shows the reset's bits cleared (30 status periods: generous
#: for a loaded host), and how often it re-sends the reset meanwhile (docs/can-protocol.md, "Session start")
RESET_CONFIRM_S = 3.0
RESET_RESEND_S = 1.0


def open_bus(options: CanOptions | None) -> can.BusABC:
    """A python-can bus from the mission's settings, the rest from python-can's configuration."""
    kwargs: dict[str, Any] = {}
    if options is not None:
        for key in ("interface", "channel", "bitrate", "port"):
            value = getattr(options, key)
            if value is not None:
                kwargs[key] = value
    try:
        return can.Bus(**kwargs)
    except (can.CanError, ValueError, ImportError, OSError, NotImplementedError) as exc:
        where = ", ".join(f"{k}={v}" for k, v in kwargs.items()) or "python-can configuration"
        raise BackendError(
            f"cannot open CAN bus ({where}): {exc}; set backend.can.interface/channel in the "
            "mission, or CAN_INTERFACE/CAN_CHANNEL, or a can.conf file"
        ) from None


def check_bus_config(options: CanOptions | None) -> None:
    """ConfigError (exit 2, before any run directory) when no usable interface is configured anywhere."""
    kwargs = {k: getattr(options, k) for k in ("interface", "channel", "bitrate")} if options is not None else {}
    hint = "set backend.can.interface/channel in the mission, or CAN_INTERFACE/CAN_CHANNEL, or a can.conf file"
    try:
        config = can.util.load_config(config={k: v for k, v in kwargs.items() if v is not None})
    except (can.CanError, ValueError) as exc:
        if "None" in str(exc):
            raise ConfigError(f"the can backend has no CAN interface configured: {hint}") from None
        raise ConfigError(f"the can backend's configuration is not usable ({exc}): {hint}") from None
    interface = config.get("interface")
    if not interface:
        raise ConfigError(f"the can backend has no CAN interface configured: {hint}")
    if interface not in can.interfaces.VALID_INTERFACES:
        known = ", ".join(sorted(can.interfaces.VALID_INTERFACES))
        raise ConfigError(f"unknown CAN interface '{interface}' (python-can knows {known}): {hint}")


def _tell(listener: Callable[[can.Message], None], msg: can.Message) -> None:
    """A raw-frame observer that fails is logged, never lets the robot's link down."""
    try:
        listener(msg)
    except Exception as exc:  # noqa: BLE001 - an observer (a viewer) must not break the control link
        log.warning("raw-frame observer failed: %s", exc)


class _Inbox(can.Listener):
    """Runs in the Notifier thread: checks each frame and queues it for the next tick."""

    def __init__(self, checker: FrameChecker) -> None:
        self.checker = checker
        self.queue: collections.deque[tuple[can.Message, float, CheckResult]] = collections.deque()
        self.error: Exception | None = None
        self.received = 0
        #: raw-frame observers (a Foxglove bridge); called in the Notifier thread, must not block
        self.listeners: list[Callable[[can.Message], None]] = []

    def on_message_received(self, msg: can.Message) -> None:
        self.received += 1
        self.queue.append((msg, time.monotonic(), self.checker.check(msg)))
        for listener in self.listeners:
            _tell(listener, msg)

    def on_error(self, exc: Exception) -> None:
        self.error = exc


class CanBackend(Backend):
    """Host side of the AIRo-5.2 CAN protocol (see ``docs/can-protocol.md``)."""

    #: the mission's ``backend: {can: ...}`` options (validated through the registry)
    Options = CanOptions

    simulated_time = False
    #: AIRo-5.2's potentiometers are analog: their noise (~0.25°) is far above the DBC's 0.01° step.
    noisy_sensors = True

    def __init__(
        self,
        robot: RobotParams,
        options: CanOptions | None = None,
        *,
        sensor_timeout_s: float = 0.2,
        run_dir: str | Path | None = None,
        bus: can.BusABC | None = None,
        period_s: float = 0.05,
        open_timeout_s: float = 2.0,
        protocol: Protocol | None = None,
        refuse_latched: bool = True,
    ) -> None:
        self.robot = robot
        #: open() refuses a robot with latched faults (a run's backend); the session start's probe does not
        self.refuse_latched = refuse_latched
        self.options = options
        self.sensor_timeout_s = sensor_timeout_s
        self.run_dir = Path(run_dir) if run_dir is not None else None
        self.period_s = period_s
        self.open_timeout_s = open_timeout_s
        self.protocol = protocol or Protocol()
        self._given_bus = bus
        self.bus: can.BusABC | None = None
        self.framelog: FrameLog | None = None
        self.checker = FrameChecker(self.protocol, ROBOT_TO_HOST_IDS, ignore_ids={COMMAND_ID, FAULT_RESET_ID})
        self.state = StateAssembler(period_s, sensor_timeout_s, self.protocol.cycle_time_s(STATUS_ID))
        self._inbox = _Inbox(self.checker)
        self._notifier: can.Notifier | None = None
        self._counter = AliveCounter()
        self._reset_counter = AliveCounter()
        self._send_lock = threading.RLock()  # safe_stop may interrupt a send
        self._send_failures = 0
        self.commands_sent = 0
        self.last_command: Command | None = None
        self._opened = False
        self._closed = False

    @classmethod
    def check_options(cls, options: Any) -> None:
        check_bus_config(options if isinstance(options, CanOptions) else None)

    @classmethod
    def from_context(cls, ctx: BackendContext) -> CanBackend:
        options = ctx.options if isinstance(ctx.options, CanOptions) else None
        return cls(
            ctx.robot,
            options,
            sensor_timeout_s=ctx.mission.safety.sensor_timeout_s,
            run_dir=ctx.run_dir,
        )

    # ------------------------------------------------------------ lifecycle

    def open(self) -> None:
        if self._opened:
            return
        self.bus = self._given_bus if self._given_bus is not None else open_bus(self.options)
        if self.run_dir is not None:
            self.framelog = FrameLog(self.run_dir / LOG_NAME)
        self._notifier = can.Notifier(self.bus, [self._inbox], timeout=0.1)
        self._opened = True
        deadline = time.monotonic() + self.open_timeout_s
        while not self.state.complete():
            self._take_in()
            if time.monotonic() > deadline:
                self.close()
                raise BackendError(self._not_answering())
            time.sleep(0.005)
        if self.refuse_latched:
            self._refuse_latched()

    def _not_answering(self) -> str:
        """Why open() gave up: which messages never came valid, and the last reason one was rejected."""
        assert self.bus is not None
        missing = [
            name + (f" ({why})" if (why := self.state.last_rejection.get(fid)) else "")
            for fid, name in STREAM_NAMES.items()
            if not self.state.valid_frames[fid]
        ]
        if self._inbox.received == 0:
            return f"no robot answering on {self.bus.channel_info}: no frame within {self.open_timeout_s:g} s"
        return (
            f"the robot on {self.bus.channel_info} sent no valid {', '.join(missing)} within "
            f"{self.open_timeout_s:g} s ({self.checker.stats.as_dict()})"
        )

    def _refuse_latched(self) -> None:
        """BackendError, in words, when the robot reports latched faults before anything was sent."""
        status = self.state.status
        if status is None or not status.faults:
            return
        self.close()
        raise BackendError(
            f"the robot reports latched faults before the run: {describe_faults(status.faults)}; nothing was "
            "sent. Clear them at the pre-run check (airo-mission run asks, or give --clear-faults)"
        )

    def close(self) -> None:
        if self._closed or not self._opened:
            self._closed = True
            return
        self._closed = True
        if self._notifier is not None:
            self._notifier.stop()
        self._take_in()  # log what came after the last tick
        if self.framelog is not None:
            self.framelog.close()
        if self.run_dir is not None:
            self._write_link_stats()
        if self.bus is not None and self._given_bus is None:
            self.bus.shutdown()

    # ------------------------------------------------------------ ticks

    def _take_in(self) -> None:
        queue = self._inbox.queue
        while queue:
            msg, rx_time, result = queue.popleft()
            if self.framelog is not None:
                self.framelog.write(msg)
            self.state.apply(result, rx_time)

    def read(self) -> SensorFrame:
        if not self._opened or self._closed:
            raise BackendError("CAN backend is not open")
        if self._inbox.error is not None:
            raise BackendError(f"CAN receive failed: {self._inbox.error}")
        self._take_in()
        return self.state.snapshot(time.monotonic())

    def _transmit(self, command: Command) -> None:
        assert self.bus is not None
        data = self.protocol.encode(COMMAND_ID, command_signals(command), self._counter.next())
        msg = can.Message(
            arbitration_id=COMMAND_ID, data=data, is_extended_id=False, is_rx=False, timestamp=time.time()
        )
        with self._send_lock:
            try:
                self.bus.send(msg, timeout=0.01)
            except can.CanError as exc:
                self._send_failures += 1
                log.warning("CAN send failed (%d in a row): %s", self._send_failures, exc)
                if self._send_failures >= _MAX_SEND_FAILURES:
                    raise BackendError(f"CAN send failed {self._send_failures} times in a row: {exc}") from None
                return
            self._send_failures = 0
            self.commands_sent += 1
            self.last_command = command
            if self.framelog is not None:
                self.framelog.write(msg)
        for listener in self._inbox.listeners:
            _tell(listener, msg)

    # ------------------------------------------------------------ session start

    @property
    def status(self) -> RobotStatus | None:
        """The newest RobotStatus (faults latched and active, firmware state, supply)."""
        return self.state.status

    def listen(self, duration_s: float) -> None:
        """Take frames in for ``duration_s`` without sending anything (the session start's stream check)."""
        deadline = time.monotonic() + duration_s
        while time.monotonic() < deadline:
            self._take_in()
            time.sleep(0.01)
        self._take_in()

    def reset_faults(self, mask: FaultFlag, timeout_s: float = RESET_CONFIRM_S) -> FaultFlag:
        """Send a FaultReset for ``mask``; the faults still latched once the robot decided (or ``timeout_s``).

        Only at the session start, before any motion command (never while
        driving): the robot clears a bit only when its cause is gone. Decided
        means a RobotStatus with the ``mask`` bits clear, or, two status
        periods after the reset, one whose remaining ``mask`` bits all have
        their cause present (``Active*``: a reset cannot clear them). A bit
        that is neither (WATCHDOG has no cause bit) is waited for up to
        ``timeout_s``, the reset re-sent every RESET_RESEND_S: on a loaded
        host the statuses taken in just after the reset may have left the
        robot before it, and udp_multicast may drop a frame.
        """
        if not self._opened or self._closed or self.bus is None:
            raise BackendError("CAN backend is not open")
        signals: dict[str, float] = {
            "ClearOverTorque": float(bool(mask & FaultFlag.OVER_TORQUE)),
            "ClearSensorRange": float(bool(mask & FaultFlag.SENSOR_RANGE)),
            "ClearWatchdog": float(bool(mask & FaultFlag.WATCHDOG)),
            "ClearSupply": float(bool(mask & FaultFlag.SUPPLY)),
        }
        first_sent = sent_at = self._send_reset(signals)
        deadline = first_sent + timeout_s
        settle_s = 2.0 * self.protocol.cycle_time_s(STATUS_ID)  # two status periods: the robot has decided
        while True:
            self._take_in()
            rx = self.state.last_rx_time(STATUS_ID)
            status = self.state.status
            if status is not None and rx is not None and rx > first_sent:
                left = status.faults & mask
                if not left or (rx > first_sent + settle_s and not left & ~status.active):
                    return status.faults
            now = time.monotonic()
            if now > deadline:
                return status.faults if status is not None else mask
            if now > sent_at + RESET_RESEND_S:
                sent_at = self._send_reset(signals)
            time.sleep(0.01)

    def _send_reset(self, signals: dict[str, float]) -> float:
        """One FaultReset frame on the bus (and in the frame log); when it went."""
        assert self.bus is not None
        data = self.protocol.encode(FAULT_RESET_ID, signals, self._reset_counter.next())
        msg = can.Message(arbitration_id=FAULT_RESET_ID, data=data, is_extended_id=False, is_rx=False)
        with self._send_lock:
            try:
                self.bus.send(msg, timeout=0.05)
            except can.CanError as exc:
                raise BackendError(f"cannot send the fault reset: {exc}") from None
            if self.framelog is not None:
                self.framelog.write(msg)
        return time.monotonic()

    def identity(self) -> dict[str, Any]:
        """The protocol version of the DBC (the protocol carries no firmware version or serial number)."""
        return {"protocol": str(self.protocol.database.version or "")}

    def add_frame_listener(self, listener: Callable[[can.Message], None]) -> None:
        """Also give ``listener`` every raw frame received and sent (Foxglove's ``/can/frames``)."""
        self._inbox.listeners.append(listener)

    def send(self, command: Command) -> None:
        if not self._opened or self._closed:
            raise BackendError("CAN backend is not open")
        self._transmit(command)

    def safe_stop(self) -> None:
        """Send one BRAKE frame now (best effort; the robot's watchdog brakes anyway)."""
        if not self._opened or self._closed or self.bus is None:
            return
        try:
            self._transmit(BRAKE)
        except (BackendError, can.CanError, OSError) as exc:
            log.warning("safe stop: BRAKE frame not sent: %s", exc)

    # ------------------------------------------------------------ reporting

    def _write_link_stats(self) -> None:
        assert self.run_dir is not None
        try:
            (self.run_dir / LINK_STATS_NAME).write_text(json.dumps(self.link_stats(), indent=2) + "\n")
        except OSError as exc:
            log.warning("cannot write %s: %s", LINK_STATS_NAME, exc.strerror)

    def link_stats(self) -> dict[str, Any]:
        """Frame counts of this run: received, checked, rejected by kind, lost, sent."""
        return {
            "received": self._inbox.received,
            **self.checker.stats.as_dict(),
            "commands_sent": self.commands_sent,
            "logged": self.framelog.frames_written if self.framelog else 0,
            "robot_status": None if self.state.status is None else {
                "faults": int(self.state.status.faults),
                "firmware_state": self.state.status.firmware_state,
            },
        }
