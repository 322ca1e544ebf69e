"""The session start across processes: a second run, and a resume after SIGTERM, start on the same robot.

The emulator runs in one process for the whole test (as a robot stays
powered between runs), ``airo-mission run`` in others, on python-can's
``udp_multicast``. Every run's end leaves the robot's watchdog latched (the
host went quiet); the next run's session start reads it, clears it with a
FaultReset (``--clear-faults``) and only then drives. Which bugs fail this:
a host that faults on the latched WATCHDOG in the first frame (the old
behaviour), an emulator that ignores the reset or clears faults whose cause
is still there, a reset refused as a repeated alive counter by the next
host process, a pre-run check that waits on a non-terminal stdin.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from can_helpers import first_line, multicast_works
from child_signals import default_sigint

pytestmark = pytest.mark.slow

AIRO = [sys.executable, "-m", "airo_mission.cli"]
GROUP = f"239.74.164.{20 + os.getpid() % 200}"
# Linux delivers a multicast datagram to every socket bound to its port that any process joined a group for
# (python-can binds the port on all addresses), so concurrent test runs on one machine need their own port too:
# a group alone let another run's emulator drive this test's host (twice the frames, a run that stalled)
PORT = 43114 + 2100 + os.getpid() % 1000

PIPE = """\
version: 1
name: long-straight
inner_diameter_m: 0.11
segments:
  - straight: {length_m: 6.0}
"""

MISSION = f"""\
version: 1
name: session-start
pipe: pipe.yaml
backend:
  can: {{interface: udp_multicast, channel: {GROUP}, port: {PORT}}}
control: {{torque_nm: -1.0, speed_mps: 0.08}}
steps:
  - straight: {{distance_m: 0.16}}
  - straight: {{distance_m: 0.24}}
"""


def _events(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines() if line.strip()]


def _run(mission: Path, *extra: str, timeout: float = 90) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*AIRO, "run", str(mission), "--json", *extra], stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, timeout=timeout)


def _distances(run_dir: Path) -> list[float]:
    rows = (run_dir / "telemetry.csv").read_text().splitlines()
    column = rows[0].split(",").index("odometry_m")
    return [float(row.split(",")[column]) for row in rows[1:]]


def _start_of_motion(run_dir: Path) -> float:
    return _distances(run_dir)[0]


def test_second_run_and_resume_start_on_the_same_robot(tmp_path: Path) -> None:
    why = multicast_works(GROUP, PORT)
    if why is not None:
        pytest.skip(why)
    (tmp_path / "pipe.yaml").write_text(PIPE, encoding="utf-8")
    mission = tmp_path / "mission.yaml"
    mission.write_text(MISSION, encoding="utf-8")
    emulator = subprocess.Popen(
        [*AIRO, "emulate", "--interface", "udp_multicast", "--channel", GROUP, "--port", str(PORT),
         "--mission", str(mission),
         "--seed", "7", "--duration-s", "240", "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint,
    )
    try:
        banner = first_line(emulator, timeout_s=60.0)
        assert banner.startswith("emulating"), banner
        time.sleep(0.3)
        # a non-terminal stdin without --yes: refused before anything is sent
        refused = _run(mission, "--out", str(tmp_path / "refused"))
        assert refused.returncode == 2, refused.stderr
        assert "--yes" in refused.stderr and not (tmp_path / "refused").exists()

        first = _run(mission, "--out", str(tmp_path / "r1"), "--yes")
        assert first.returncode == 0, first.stderr
        time.sleep(0.5)  # the robot's watchdog latches 0.2 s after the host went quiet

        # the latched watchdog, without --clear-faults: refused in words, nothing moved, no run directory
        latched = _run(mission, "--out", str(tmp_path / "latched"), "--yes")
        assert latched.returncode == 3, latched.stderr
        assert "WATCHDOG: no host command came for 0.2 s" in latched.stderr, latched.stderr
        assert "--clear-faults" in latched.stderr and "FaultFlag" not in latched.stderr
        assert not (tmp_path / "latched").exists()

        second = tmp_path / "r2"
        proc = subprocess.Popen(
            [*AIRO, "run", str(mission), "--out", str(second), "--yes", "--clear-faults", "--json"],
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            preexec_fn=default_sigint,
        )
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:  # into the second step, then SIGTERM
            if (second / "events.jsonl").exists() and any(
                e["event"] == "step_entered" and e.get("step") == 1 for e in _events(second)
            ):
                break
            time.sleep(0.1)
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == 143, err
        assert "cleared: WATCHDOG" in err, err
        time.sleep(0.5)

        resumed = _run(mission, "--resume", str(second), "--yes", "--clear-faults")
        assert resumed.returncode == 0, resumed.stderr
        summary = json.loads(resumed.stdout)
        assert summary["result"] == "completed", summary["reason"]
    finally:
        emulator.send_signal(signal.SIGINT)
        emu_out, emu_err = emulator.communicate(timeout=30)
    for run_dir in (tmp_path / "r1", second):
        assert not [e for e in _events(run_dir) if e["event"] == "fault"], _events(run_dir)
    assert [e["event"] for e in _events(second)].count("resumed") == 1
    # each run starts where the robot is: the second run's first row is past the first run's end
    assert _start_of_motion(second) > 0.15
    stats = json.loads(emu_out)
    assert stats["fault_resets"] >= 2 and stats["faults_cleared"] & 4  # WATCHDOG cleared by the resets
    # the resumed segment goes on from where the robot stopped: no jump in distance between rows,
    # and the whole run covers the mission's 0.40 m from where it started
    distances = _distances(second)
    assert max(abs(b - a) for a, b in zip(distances[:-1], distances[1:], strict=True)) < 0.02
    assert distances[-1] - distances[0] >= 0.40 - 0.03
