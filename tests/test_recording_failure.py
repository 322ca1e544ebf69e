"""A disk that fills during a run: the robot is braked first, the run ends faulted (exit 3), nothing half-written.

On a real, small tmpfs (root can mount one here; skipped with the reason where
it cannot): the run starts, its telemetry fills the file system, and the
recorder's OSError becomes a ``recording_failed`` fault like any other.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from airo_mission.backends.base import Mode
from airo_mission.engine.session import Session
from airo_mission.mission.loader import load_mission

ROOT = Path(__file__).resolve().parent.parent
SURVEY = ROOT / "missions" / "survey.yaml"


@pytest.fixture
def small_fs(tmp_path: Path) -> Iterator[Path]:
    """A 48 KiB tmpfs: room for the start of a run, not for its whole telemetry."""
    if shutil.which("mount") is None:
        pytest.skip("no mount command")
    mnt = tmp_path / "small"
    mnt.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=48k", "tmpfs", str(mnt)], capture_output=True,
                          text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip() or done.returncode}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def test_a_disk_that_fills_mid_run_brakes_the_robot_and_ends_faulted(small_fs: Path) -> None:
    session = Session(load_mission(SURVEY), backend_name="sim", out_dir=small_fs / "run")
    backend = session.backend
    result = session.run()
    assert result.exit_code == 3
    assert result.summary["result"] == "faulted" and result.summary["reason"].startswith("recording_failed")
    assert "No space left on device" in result.summary["reason"]
    assert backend.firmware.mode is Mode.BRAKE  # type: ignore[attr-defined]  # braked before anything else
    text = (small_fs / "run" / "telemetry.csv").read_text()
    rows = text[: text.rfind("\n") + 1].splitlines()  # whole lines: the write the full disk cut is torn
    # it recorded for a while, then the disk was full: the header, the ticks', and the failing tick's own row
    # (recorded before the write that failed; the summary counts only completed ticks) at most
    assert 10 < len(rows) <= result.summary["ticks"] + 2
    assert not list(small_fs.glob("**/*.tmp"))  # no stray temporary file beside the record
