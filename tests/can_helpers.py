"""Helpers shared by the CAN tests: missions written to disk, SIL runs, frame-log analysis."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from airo_mission.backends.base import Mode
from airo_mission.backends.can.checks import FrameChecker
from airo_mission.backends.can.framelog import read_frames
from airo_mission.backends.can.protocol import (
    COMMAND_ID,
    ROBOT_TO_HOST_IDS,
    Protocol,
    command_from_signals,
)
from airo_mission.backends.can.sil import SilCanBackend, sil_backend
from airo_mission.engine.session import RunResult, execute
from airo_mission.mission.loader import LoadedMission, load_mission

PROTOCOL = Protocol()

# Course A of Table III, shortened for real time: the paper's T-branch settings,
# the robot's top speed, a short run-out after the tee (~12 s).
COURSE_A_QUICK = """\
version: 1
name: course-A-can
pipe: courses/A
backend:
  can: {interface: virtual}
control: {torque_nm: -1.0, speed_mps: 0.08}
safety: {sensor_timeout_s: 0.2}
steps:
  - straight: {distance_m: 0.25}
  - tbranch:
      exit: main
      trajectory: {alpha_deg: 35, beta_deg: 15, omega_rad_s: 1.6}
      detector: {moving_average: {threshold_deg: 1.0, min_samples: 10}}
      retry: {attempts: 5, backoff_m: 0.25}
  - straight: {distance_m: 0.05}
"""


def straight_mission(distance_m: float) -> str:
    """A one-step mission in course A's straight lead-in (distance_m / 0.08 m/s seconds)."""
    return f"""\
version: 1
name: can-straight
pipe: courses/A
backend:
  can: {{interface: virtual}}
control: {{torque_nm: -1.0, speed_mps: 0.08}}
safety: {{sensor_timeout_s: 0.2}}
steps:
  - straight: {{distance_m: {distance_m}}}
"""


def write_mission(tmp_path: Path, text: str, name: str = "mission.yaml") -> LoadedMission:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return load_mission(path)


def run_sil(
    loaded: LoadedMission, run_dir: Path, *, seed: int = 1, **kwargs: Any
) -> tuple[RunResult, SilCanBackend]:
    backend = sil_backend(loaded, run_dir=run_dir, seed=seed, **kwargs)
    return execute(loaded, backend=backend, out_dir=run_dir, seed=seed), backend


@dataclass
class LogFacts:
    """What a frame log says about a run."""

    commands: list[tuple[float, Mode]]  # (timestamp, mode) of every HostCommand sent
    last_good_rx: dict[int, float]  # last accepted frame time per robot→host id
    rx_frames: int
    verdicts: dict[str, int]


def log_facts(run_dir: Path) -> LogFacts:
    checker = FrameChecker(PROTOCOL, ROBOT_TO_HOST_IDS, log_first=0, log_every=10**9)
    commands: list[tuple[float, Mode]] = []
    last_good: dict[int, float] = {}
    rx = 0
    for msg in read_frames(run_dir):
        if msg.is_rx:
            rx += 1
            if checker.check(msg).ok:
                last_good[msg.arbitration_id] = msg.timestamp
        elif msg.arbitration_id == COMMAND_ID:
            commands.append((msg.timestamp, command_from_signals(PROTOCOL.decode(COMMAND_ID, msg.data)).mode))
    return LogFacts(commands, last_good, rx, dict(checker.stats.verdicts))


def transitions(result: RunResult) -> list[tuple[str, str]]:
    return [(e["from"], e["to"]) for e in result.events if e["event"] == "transition"]


def telemetry_rows(run_dir: Path) -> int:
    lines = (run_dir / "telemetry.csv").read_text(encoding="utf-8").splitlines()
    return len(lines) - 1


def multicast_works(group: str, port: int | None = None) -> str | None:
    """None if two udp_multicast buses on ``group`` hear each other, else why not (a skip reason)."""
    import time

    import can

    try:
        extra = {} if port is None else {"port": port}
        tx = can.Bus(interface="udp_multicast", channel=group, **extra)
        rx = can.Bus(interface="udp_multicast", channel=group, **extra)
    except Exception as exc:  # noqa: BLE001 - any failure to open means: not here
        return f"udp_multicast cannot open {group}: {exc}"
    try:
        tx.send(can.Message(arbitration_id=0x7F0, data=b"probe", is_extended_id=False))
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline:
            msg = rx.recv(0.2)
            if msg is not None and msg.arbitration_id == 0x7F0:
                return None
        return f"no multicast route: a frame sent to {group} did not come back within 2 s"
    finally:
        tx.shutdown()
        rx.shutdown()


def first_line(proc: Any, timeout_s: float) -> str:
    """The first line ``proc`` writes on stderr, waiting at most ``timeout_s`` (slow machines start slowly)."""
    import select

    assert proc.stderr is not None
    ready, _, _ = select.select([proc.stderr], [], [], timeout_s)
    return str(proc.stderr.readline()) if ready else f"(nothing on stderr within {timeout_s} s) "
