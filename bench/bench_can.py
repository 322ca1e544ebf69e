"""CAN path benchmark: receive+check+decode throughput, and host-loop timing at 20 Hz.

Prints one JSON document:

* ``frames_per_s``: robot→host frames the ``can`` backend receives (Notifier
  thread), checks (id, length, CRC, counter, range), decodes and assembles
  into state, over python-can's ``virtual`` bus, sender in another thread;
  ``frames_per_s_with_log`` the same with the BLF frame log on.
* ``raw_virtual_frames_per_s``: the same frames through the same bus and a
  Notifier with a listener that only counts them, measured in the same run;
  ``ratio_to_raw_virtual`` = frames_per_s / raw.
* ``ratio_to_1mbit_bus``: frames_per_s / 8000 (what a 1 Mbit/s bus carries
  with 8-byte frames).
* ``loop_lateness_ms`` {p50, p99, max} and ``overruns``: the host loop at
  20 Hz (read, send on a drift-free schedule) against the emulator over the
  virtual bus for ``--duration-s`` (default 60 s).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import threading
import time
from pathlib import Path

import can
import numpy as np

from airo_mission.backends.base import Command, Mode
from airo_mission.backends.can.backend import CanBackend
from airo_mission.backends.can.protocol import (
    DRIVE_ID,
    IMU_ID,
    JOINT_ID,
    STATUS_ID,
    AliveCounter,
    Protocol,
)
from airo_mission.backends.can.sil import SilCanBackend, build_sim, unique_channel
from airo_mission.robot.params import RobotParams

ONE_MBIT_FRAMES_PER_S = 8000.0


def _frames(n: int, protocol: Protocol) -> list[can.Message]:
    """n valid robot→host frames, ids in the robot's order, counters running."""
    counters = {fid: AliveCounter() for fid in (JOINT_ID, DRIVE_ID, IMU_ID, STATUS_ID)}
    signals = {
        JOINT_ID: {"Psi1": -34.46, "Psi2": -46.03, "Tau3": -1.0, "ModeEcho": 1},
        DRIVE_ID: {"Odometry": 1.234, "WheelSpeed": 0.05, "MotorCurrent": 0.75},
        IMU_ID: {"RollAngle": 1.5, "RollRate": 0.0},
        STATUS_ID: {"FirmwareState": 2, "SupplyVoltage": 24.0, "RobotTime": 12.0},
    }
    order = (JOINT_ID, DRIVE_ID, IMU_ID, STATUS_ID)
    out = []
    for k in range(n):
        fid = order[k % 4]
        data = protocol.encode(fid, signals[fid], counters[fid].next())
        out.append(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
    return out


def _send_all(bus: can.BusABC, frames: list[can.Message]) -> None:
    for msg in frames:
        bus.send(msg)


class _Count(can.Listener):
    def __init__(self) -> None:
        self.n = 0

    def on_message_received(self, msg: can.Message) -> None:
        self.n += 1


def raw_rate(frames: list[can.Message]) -> float:
    channel = unique_channel("bench-raw")
    tx, rx = can.Bus(interface="virtual", channel=channel), can.Bus(interface="virtual", channel=channel)
    counter = _Count()
    notifier = can.Notifier(rx, [counter], timeout=0.05)
    try:
        t0 = time.perf_counter()
        sender = threading.Thread(target=_send_all, args=(tx, frames))
        sender.start()
        while counter.n < len(frames):
            time.sleep(0.001)
        elapsed = time.perf_counter() - t0
        sender.join()
    finally:
        notifier.stop()
        tx.shutdown()
        rx.shutdown()
    return len(frames) / elapsed


def backend_rate(frames: list[can.Message], protocol: Protocol, log_dir: Path | None) -> float:
    channel = unique_channel("bench-backend")
    tx, rx = can.Bus(interface="virtual", channel=channel), can.Bus(interface="virtual", channel=channel)
    backend = CanBackend(RobotParams(), bus=rx, run_dir=log_dir, protocol=protocol)
    try:
        _send_all(tx, frames[:4])  # one of each message, so open() finds a robot
        backend.open()
        backend.read()
        rest = frames[4:]
        base = backend.checker.stats.accepted
        t0 = time.perf_counter()
        sender = threading.Thread(target=_send_all, args=(tx, rest))
        sender.start()
        while backend.checker.stats.accepted - base < len(rest):
            backend._take_in()  # what read() does each tick: log, assemble state
            time.sleep(0.001)
        backend._take_in()
        elapsed = time.perf_counter() - t0
        sender.join()
        assert backend.checker.stats.rejected == 0
    finally:
        backend.close()
        tx.shutdown()
        rx.shutdown()
    return len(rest) / elapsed


def loop_timing(duration_s: float) -> dict[str, object]:
    robot = RobotParams()
    with tempfile.TemporaryDirectory() as tmp:
        backend = SilCanBackend(robot, build_sim(None, robot, seed=0), run_dir=Path(tmp))
        backend.open()
        period = backend.period_s
        lateness: list[float] = []
        overruns = 0
        drive = Command(Mode.TORQUE, torque_nm=-1.0, wheel_speed_mps=0.05)
        try:
            start = time.monotonic()
            k = 0
            while True:
                deadline = start + k * period
                now = time.monotonic()
                if now < deadline:
                    time.sleep(deadline - now)
                elif k > 0:
                    overruns += 1
                lateness.append(time.monotonic() - deadline)
                backend.read()
                backend.send(drive)
                k += 1
                if k * period >= duration_s:
                    break
            stats = backend.link_stats()
        finally:
            backend.safe_stop()
            backend.close()
    late_ms = np.asarray(lateness) * 1000.0
    return {
        "loop_lateness_ms": {
            "p50": round(float(np.percentile(late_ms, 50)), 3),
            "p99": round(float(np.percentile(late_ms, 99)), 3),
            "max": round(float(late_ms.max()), 3),
        },
        "overruns": overruns,
        "ticks": k,
        "loop_duration_s": duration_s,
        "loop_rejected_frames": stats["rejected"],
        "loop_lost_frames": stats["lost_frames"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=40_000, help="frames for the throughput runs")
    parser.add_argument("--duration-s", type=float, default=60.0, help="length of the 20 Hz loop run")
    parser.add_argument("--repeat", type=int, default=3, help="throughput runs of each kind (best counts)")
    args = parser.parse_args()
    protocol = Protocol()
    # Best of --repeat each (the machine is shared; the best run is the least disturbed).
    raw = max(raw_rate(_frames(args.frames, protocol)) for _ in range(args.repeat))
    fps = max(backend_rate(_frames(args.frames, protocol), protocol, None) for _ in range(args.repeat))
    with tempfile.TemporaryDirectory() as tmp:
        fps_log = max(
            backend_rate(_frames(args.frames, protocol), protocol, Path(tmp) / str(i)) for i in range(args.repeat)
        )
    result: dict[str, object] = {
        "frames": args.frames,
        "repeat": args.repeat,
        "frames_per_s": round(fps, 1),
        "frames_per_s_with_log": round(fps_log, 1),
        "raw_virtual_frames_per_s": round(raw, 1),
        "ratio_to_raw_virtual": round(fps / raw, 3),
        "ratio_to_1mbit_bus": round(fps / ONE_MBIT_FRAMES_PER_S, 2),
    }
    result.update(loop_timing(args.duration_s))
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
