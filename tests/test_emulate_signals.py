"""``airo-mission emulate`` stops on Ctrl-C and SIGTERM, whatever SIGINT disposition it was started with.

Which bug makes this fail: the emulator relying on Python's default
KeyboardInterrupt — started as a shell's background job (SIGINT ignored) it
then cannot be stopped with SIGINT, and SIGTERM ends it without its report
or a shut bus (the robot side of the two-process CAN set-up, docs/can-protocol.md).
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from collections.abc import Callable

import pytest
from can_helpers import first_line
from child_signals import default_sigint, ignore_sigint

AIRO = [sys.executable, "-m", "airo_mission.cli"]


@pytest.mark.parametrize(
    ("start", "sig", "stopped_by"),
    [(ignore_sigint, signal.SIGINT, "interrupt"), (default_sigint, signal.SIGINT, "interrupt"),
     (ignore_sigint, signal.SIGTERM, "sigterm")],
    ids=["sigint-ignored-at-start", "sigint", "sigterm"],
)
def test_emulate_stops_with_its_report(start: Callable[[], None], sig: signal.Signals, stopped_by: str) -> None:
    proc = subprocess.Popen(
        [*AIRO, "emulate", "--interface", "virtual", "--channel", f"emu-signals-{sig}", "--pipe", "courses/A",
         "--seed", "1", "--duration-s", "120", "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=start,
    )
    try:
        banner = first_line(proc, timeout_s=60.0)  # printed once its bus is open
        assert banner.startswith("emulating"), banner
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert json.loads(out)["stopped_by"] == stopped_by
    assert "Traceback" not in err
