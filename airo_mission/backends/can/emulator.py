"""The robot side of the CAN protocol, emulated: the simulator's plant and firmware behind the bus.

A real-time loop at the robot's 20 Hz on any python-can bus. Each period it
applies the newest valid HostCommand to the wrapped simulator backend (which
owns the only robot model; see :mod:`airo_mission.backends.sim`), advances it
one period with ``read()`` and sends JointState, DriveState and ImuState; the
RobotStatus heartbeat goes out at its own (slower) DBC cycle time.

Firmware behaviour it adds on top of the simulator:

* **Watchdog.** No valid command for ``watchdog_s`` (0.2 s): the emulator
  commands BRAKE itself and latches the WATCHDOG fault bit (firmware state
  BRAKED).
* **Latched faults, cleared like a drive clears them.** Every fault bit
  (the simulator's over-torque, sensor range and supply, a non-finite
  reading, the watchdog) latches: the robot brakes and ignores motion
  commands until a FaultReset frame clears it, which it does only for the
  bits whose cause is gone (``Active*`` clear in RobotStatus); a WATCHDOG is
  always cleared (the reset frame is the host talking). A cleared watchdog
  disarms it and parks the robot again until the next command, which
  re-locks the phase (docs/can-protocol.md, "Session start").
* **Parked until the host talks.** Until the first valid command the plant is
  not advanced (the robot is parked and braked) and the first reading is
  repeated, so a software-in-the-loop run starts from the same state and noise
  stream as the dry-run of the same seed.
* **Phase lock to the host.** The first command re-phases the loop so commands
  arrive half a period after each step; later ones slew it by at most 2 ms per
  period (like firmware that syncs its control cycle to the master's frames).
  This keeps "read newest, then command" in the same order as in simulation.
* **Saturating sensors.** NaN or out-of-bits readings are sent railed, with the
  SENSOR_RANGE bit set.

Not modelled: bus-off, error frames, boot sequence timing, supply sag (the
supply reads a constant nominal voltage unless the simulator reports SUPPLY).
Motor current is the simulator's if it reports one, else a simple
speed-proportional estimate (documented in docs/can-protocol.md).
"""

from __future__ import annotations

import collections
import logging
import math
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import can

from airo_mission.backends.base import BRAKE, Backend, Command, FaultFlag, SensorFrame
from airo_mission.backends.can.checks import FrameChecker
from airo_mission.backends.can.fault_latch import FaultLatch
from airo_mission.backends.can.protocol import (
    COMMAND_ID,
    DRIVE_ID,
    FAULT_RESET_ID,
    IMU_ID,
    JOINT_ID,
    STATUS_ID,
    AliveCounter,
    Protocol,
    command_from_signals,
)
from airo_mission.errors import AiroMissionError, BackendError
from airo_mission.robot.params import RobotParams
from airo_mission.robot.sensing import tau3_nm

__all__ = ["Emulator", "EmulatorStats", "FirmwareState"]

log = logging.getLogger("airo_mission.can.emulator")


class FirmwareState:
    """Values of the RobotStatus ``FirmwareState`` signal."""

    BOOT = 0
    READY = 1
    RUNNING = 2
    BRAKED = 3
    FAULT = 4


NOMINAL_SUPPLY_V = 24.0
LOW_SUPPLY_V = 9.0
_PLL_MAX_SLEW_S = 0.002
_PLL_GAIN = 0.3
_NO_LOAD_CURRENT_A = 0.15
_CURRENT_PER_MPS_A = 12.0


@dataclass
class EmulatorStats:
    steps: int = 0
    frames_sent: int = 0
    commands_received: int = 0
    watchdog_trips: int = 0
    #: FaultReset frames received, and the fault bits they cleared (FaultFlag values, OR-ed)
    fault_resets: int = 0
    faults_cleared: int = 0
    overruns: int = 0
    stopped_by: str = ""
    rejected: dict[str, object] = field(default_factory=dict)
    #: When commands arrived after the step before them [ms], the last 1000 (half a period = locked).
    command_offsets_ms: collections.deque[float] = field(default_factory=lambda: collections.deque(maxlen=1000))


class Emulator:
    """The robot on a bus. ``run()`` blocks; ``start()`` runs it in a thread (``stop()`` ends it).

    ``sim`` is any backend with simulated time (normally the SimBackend); the
    emulator opens and closes it. ``stop_at_odometry_m`` makes the robot go
    silent once it has driven that far (a fault drill: power loss mid-pipe).
    """

    def __init__(
        self,
        bus: can.BusABC,
        sim: Backend,
        robot: RobotParams,
        *,
        period_s: float = 0.05,
        watchdog_s: float = 0.2,
        wait_for_host: bool = True,
        phase_lock: bool = True,
        stop_at_odometry_m: float | None = None,
        protocol: Protocol | None = None,
    ) -> None:
        self.bus = bus
        self.sim = sim
        self.robot = robot
        self.period_s = period_s
        self.watchdog_s = watchdog_s
        self.wait_for_host = wait_for_host
        self.phase_lock = phase_lock
        self.stop_at_odometry_m = stop_at_odometry_m
        self.protocol = protocol or Protocol()
        self.checker = FrameChecker(self.protocol, {COMMAND_ID, FAULT_RESET_ID})
        self.stats = EmulatorStats()
        self._counters = {fid: AliveCounter() for fid in (STATUS_ID, JOINT_ID, DRIVE_ID, IMU_ID)}
        self._status_every = max(1, round(self.protocol.cycle_time_s(STATUS_ID) / period_s))
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None
        self._pending: Command | None = None
        self._last_cmd_time: float | None = None
        self._host_seen = False
        self._rephase_at: float | None = None
        self._last_step_time = 0.0
        self._slew_s = 0.0
        self._prev_roll_deg: float | None = None
        self.faults = FaultLatch()  # latched until a FaultReset clears them, cause gone
        self._t0 = 0.0
        #: Set once the loop runs (frames are on the bus).
        self.ready = threading.Event()

    # ------------------------------------------------------------ threads

    def start(self, duration_s: float | None = None) -> Emulator:
        """Run in a daemon thread; returns once the first frames are on the bus."""
        self._thread = threading.Thread(
            target=self._run_captured, args=(duration_s,), name="airo-emulator", daemon=True
        )
        self._thread.start()
        self.ready.wait(timeout=5.0)
        return self

    def _run_captured(self, duration_s: float | None) -> None:
        try:
            self.run(duration_s)
        except BaseException as exc:  # reported to whoever joins the thread
            self._error = exc
            self.ready.set()

    def request_stop(self) -> None:
        """End the loop at its next period; only sets a flag, so a signal handler may call it."""
        self._stop.set()

    def stop(self, timeout_s: float = 2.0) -> EmulatorStats:
        """End the loop (idempotent) and wait for the thread; re-raises its error."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout_s)
        if self._error is not None:
            error, self._error = self._error, None
            raise error
        return self.stats

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    # ------------------------------------------------------------ loop

    def run(self, duration_s: float | None = None) -> EmulatorStats:
        """The real-time loop; returns when stopped, after ``duration_s``, or on Ctrl-C."""
        self.sim.open()
        try:
            self._t0 = time.monotonic()
            end = None if duration_s is None else self._t0 + duration_s
            frame = self.sim.read()
            self._last_step_time = time.monotonic()
            self._send_frames(frame, 0)
            self.ready.set()
            next_t = self._last_step_time + self.period_s
            step = 0
            while not self._stop.is_set():
                self._receive_until(next_t)
                if self._stop.is_set():
                    break
                now = time.monotonic()
                if end is not None and now >= end:
                    self.stats.stopped_by = "duration"
                    break
                self._last_step_time = now
                stepped = self._step(frame, now)
                if stepped is None:  # the simulator says the robot is silent this period
                    next_t = self._schedule(next_t, now)
                    continue
                frame = stepped
                if (
                    self.stop_at_odometry_m is not None
                    and frame.odometry_m >= self.stop_at_odometry_m
                ):
                    self.stats.stopped_by = "stop_at_odometry_m"
                    log.warning("emulator: going silent at %.3f m (fault drill)", frame.odometry_m)
                    break
                step += 1
                self._send_frames(frame, step)
                next_t = self._schedule(next_t, now)
            self.stats.stopped_by = self.stats.stopped_by or "stop"
        except KeyboardInterrupt:
            self.stats.stopped_by = "interrupt"
        finally:
            self.stats.rejected = self.checker.stats.as_dict()
            self.sim.close()
        return self.stats

    def _schedule(self, next_t: float, now: float) -> float:
        if self._rephase_at is not None:
            # First command: steps half a period after it, from the next one on (phase lock).
            next_t = self._rephase_at + self.period_s / 2
            while next_t <= now:
                next_t += self.period_s
            self._rephase_at = None
        else:
            next_t += self.period_s + self._slew_s
        self._slew_s = 0.0
        if next_t < now:  # overran a whole period: start the schedule afresh
            self.stats.overruns += 1
            next_t = now + self.period_s
        return next_t

    def _receive_until(self, deadline: float) -> None:
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0 or self._stop.is_set():
                return
            msg = self.bus.recv(timeout=min(remaining, 0.05))
            if msg is None:
                continue
            arrival = time.monotonic()
            if msg.arbitration_id not in (COMMAND_ID, FAULT_RESET_ID):
                continue  # other robot frames (receive_own_messages) or foreign traffic
            if msg.arbitration_id == FAULT_RESET_ID:
                # an event frame from a host session that may be new: a repeat would only be a duplicate
                self.checker.forget_counter(FAULT_RESET_ID)
            result = self.checker.check(msg)
            if not result.ok or result.signals is None:
                continue
            if msg.arbitration_id == FAULT_RESET_ID:
                self._reset(result.signals)
                continue
            try:
                command = command_from_signals(result.signals)
            except (ValueError, KeyError):
                continue
            self.stats.commands_received += 1
            self._pending = command
            self._last_cmd_time = arrival
            if not self._host_seen:
                self._host_seen = True
                if self.phase_lock:
                    self._rephase_at = arrival
            offset = (arrival - self._last_step_time) % self.period_s
            self.stats.command_offsets_ms.append(offset * 1000.0)
            if self.phase_lock and self._rephase_at is None:
                error = offset - self.period_s / 2
                self._slew_s = max(-_PLL_MAX_SLEW_S, min(_PLL_MAX_SLEW_S, _PLL_GAIN * error))

    def _reset(self, signals: dict[str, float]) -> None:
        """A FaultReset: clear the asked-for latched bits whose cause is gone (WATCHDOG always)."""
        asked, clear = self.faults.reset(signals)
        self.stats.fault_resets += 1
        self.stats.faults_cleared |= int(clear)
        if clear & FaultFlag.WATCHDOG:
            # disarmed until the next command, which re-locks the phase (parked until then)
            self._last_cmd_time = None
            self._host_seen = False
            self._pending = None
        log.info("emulator: fault reset asked %s, cleared %s, still latched %s", asked, clear, self.faults.latched)

    def _watchdog_tripped(self, now: float) -> bool:
        if self._last_cmd_time is None:
            return False
        return now - self._last_cmd_time > self.watchdog_s

    def _step(self, frame: SensorFrame, now: float) -> SensorFrame | None:
        self.stats.steps += 1
        if self.wait_for_host and not self._host_seen:
            return frame  # parked: the plant does not advance, the reading repeats
        if self._watchdog_tripped(now) and self.faults.trip_watchdog():
            self.stats.watchdog_trips += 1
            log.warning("emulator: no command for %.2f s, braking", now - (self._last_cmd_time or now))
            self.checker.reset_counters()  # the host's session ended: its next one counts afresh
        if self.faults.latched:  # a latched fault brakes until a FaultReset clears it
            self.sim.send(BRAKE)
            self._pending = None
        elif self._pending is not None:
            self.sim.send(self._pending)
            self._pending = None
        try:
            return self.sim.read()
        except BackendError as exc:  # the simulator's comm_loss fault: nothing goes out
            log.debug("emulator: silent period: %s", exc)
            return None

    # ------------------------------------------------------------ frames

    def _motor_current_a(self, frame: SensorFrame) -> float:
        truth: dict[str, Any] | None = None
        try:
            truth = self.sim.ground_truth()
        except (AiroMissionError, AttributeError, NotImplementedError):
            truth = None
        if truth and isinstance(truth.get("motor_current_a"), (int, float)):
            return float(truth["motor_current_a"])
        speed = frame.wheel_speed_mps
        if abs(speed) < 1e-6:
            return 0.0
        return math.copysign(_NO_LOAD_CURRENT_A + _CURRENT_PER_MPS_A * abs(speed), speed)

    def _send_frames(self, frame: SensorFrame, step: int) -> None:
        active = FaultFlag(frame.faults) & ~FaultFlag.WATCHDOG  # the emulator owns the watchdog
        psi1, psi2 = frame.psi1_deg, frame.psi2_deg
        if not (math.isfinite(psi1) and math.isfinite(psi2)):
            active |= FaultFlag.SENSOR_RANGE
            tau3 = float("nan")
        else:
            tau3 = tau3_nm(psi1, psi2, self.robot)
        faults = self.faults.observe(active)
        roll = frame.roll_deg
        roll_rate = 0.0
        if self._prev_roll_deg is not None and math.isfinite(roll):
            roll_rate = (roll - self._prev_roll_deg) / self.period_s
        self._prev_roll_deg = roll
        self._put(JOINT_ID, {"Psi1": psi1, "Psi2": psi2, "Tau3": tau3, "ModeEcho": int(frame.mode)})
        self._put(
            DRIVE_ID,
            {
                "Odometry": frame.odometry_m,
                "WheelSpeed": frame.wheel_speed_mps,
                "MotorCurrent": self._motor_current_a(frame),
            },
        )
        self._put(IMU_ID, {"RollAngle": roll, "RollRate": roll_rate})
        if step % self._status_every == 0:
            if faults & ~FaultFlag.WATCHDOG:
                state = FirmwareState.FAULT
            elif faults & FaultFlag.WATCHDOG:
                state = FirmwareState.BRAKED
            elif self._host_seen:
                state = FirmwareState.RUNNING
            else:
                state = FirmwareState.READY
            self._put(
                STATUS_ID,
                {
                    "FaultOverTorque": int(bool(faults & FaultFlag.OVER_TORQUE)),
                    "FaultSensorRange": int(bool(faults & FaultFlag.SENSOR_RANGE)),
                    "FaultWatchdog": int(bool(faults & FaultFlag.WATCHDOG)),
                    "FaultSupply": int(bool(faults & FaultFlag.SUPPLY)),
                    "ActiveOverTorque": int(bool(active & FaultFlag.OVER_TORQUE)),
                    "ActiveSensorRange": int(bool(active & FaultFlag.SENSOR_RANGE)),
                    "ActiveSupply": int(bool(active & FaultFlag.SUPPLY)),
                    "FirmwareState": state,
                    "SupplyVoltage": LOW_SUPPLY_V if faults & FaultFlag.SUPPLY else NOMINAL_SUPPLY_V,
                    "RobotTime": time.monotonic() - self._t0,
                },
            )

    def _put(self, frame_id: int, signals: dict[str, float]) -> None:
        data = self.protocol.encode(frame_id, signals, self._counters[frame_id].next())
        msg = can.Message(arbitration_id=frame_id, data=data, is_extended_id=False)
        try:
            self.bus.send(msg, timeout=0.01)
            self.stats.frames_sent += 1
        except can.CanError as exc:
            log.warning("emulator: send failed: %s", exc)
