"""The CAN path across processes: ``airo-mission emulate`` in one process, ``airo-mission run`` in another.

python-can's ``virtual`` bus works inside one process only, so every other
CAN test keeps host and emulator together. Here they are two real
``airo-mission`` processes on python-can's ``udp_multicast`` interface (msgpack
is in the test extras), as docs/can-protocol.md tells a user
to run them. The test needs a multicast route on the machine: without one (a
network namespace with only ``lo``) it is skipped with that reason, which the
probe below checks first with two buses in this process.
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
#: A group of its own per test process, so concurrent runs on one machine do not hear each other.
GROUP = f"239.74.163.{20 + os.getpid() % 200}"
# Linux delivers a multicast datagram to every socket bound to its port that any process joined a group for
# (python-can binds the port on all addresses), so concurrent test runs on one machine need their own port too:
# a group alone let another run's emulator drive this test's host (twice the frames, a run that stalled)
PORT = 43114 + 100 + os.getpid() % 1000

MISSION = f"""\
version: 1
name: cross-process
pipe: courses/A
backend:
  can: {{interface: udp_multicast, channel: {GROUP}, port: {PORT}}}
control: {{torque_nm: -1.0, speed_mps: 0.08}}
steps:
  - straight: {{distance_m: 0.16}}
"""


def test_a_mission_runs_against_the_emulator_in_another_process(tmp_path: Path) -> None:
    why = multicast_works(GROUP, PORT)
    if why is not None:
        pytest.skip(why)
    mission = tmp_path / "mission.yaml"
    mission.write_text(MISSION, encoding="utf-8")
    emulator = subprocess.Popen(
        [*AIRO, "emulate", "--interface", "udp_multicast", "--channel", GROUP, "--port", str(PORT),
         "--mission", str(mission),
         "--seed", "1", "--duration-s", "60", "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint,
    )
    try:
        banner = first_line(emulator, timeout_s=60.0)  # printed once its bus is open
        assert banner.startswith("emulating"), banner + emulator.communicate()[1]
        time.sleep(0.3)  # a few of its 20 Hz frames are on the wire
        run_dir = tmp_path / "run"
        host = subprocess.run(
            [*AIRO, "run", str(mission), "--out", str(run_dir), "--json", "--yes"],  # no terminal: --yes starts it
            capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL,
        )
    finally:
        emulator.send_signal(signal.SIGINT)
        emu_out, emu_err = emulator.communicate(timeout=30)
    assert host.returncode == 0, host.stderr
    summary = json.loads(host.stdout)
    assert summary["result"] == "completed", summary["reason"]
    assert 38 <= summary["ticks"] <= 44  # 0.16 m at 0.08 m/s: 2 s of 50 ms ticks
    events = [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()]
    assert not [e for e in events if e["event"] == "fault"]
    rows = (run_dir / "telemetry.csv").read_text().splitlines()[1:]
    assert len(rows) == summary["ticks"]
    assert (run_dir / "frames.blf").stat().st_size > 0
    # the robot side: it heard every command over the wire, all of them valid
    assert emulator.returncode == 0, emu_err
    stats = json.loads(emu_out)
    assert stats["commands_received"] >= summary["ticks"]
    assert stats["rejected_frames"]["rejected"] == 0
    assert stats["frames_sent"] > stats["commands_received"]  # JointState + status frames at 20 Hz
