"""A dry-run writes its checkpoints and summary atomically without fsync; a real-time run fsyncs them.

Issue 25 item 5: no synchronous flush on a dry-run's path where no atomic
claim needs one. The rename makes a checkpoint atomic for every process (a
crash or kill leaves the old or the new file); the fsync only guards a power
cut, which a simulated run answers by being run again. Behaviour, not timing:
the fsyncs are counted on the real files' descriptors.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from airo_mission.engine.checkpoint import (
    CHECKPOINT_FILE,
    Checkpoint,
    Checkpointer,
    write_checkpoint,
)
from airo_mission.engine.clock import WallClock
from airo_mission.engine.session import Session, execute
from airo_mission.mission.loader import load_mission
from airo_mission.telemetry.recorder import SUMMARY_FILE

REPO = Path(__file__).resolve().parent.parent


def _fsynced_names(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """The file names each os.fsync is called on (through /proc/self/fd)."""
    names: list[str] = []
    real = os.fsync

    def fsync(fd: int) -> None:
        names.append(Path(os.readlink(f"/proc/self/fd/{fd}")).name)
        real(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    return names


def test_a_dry_run_writes_checkpoints_and_summary_without_fsync(tmp_path: Path,
                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    names = _fsynced_names(monkeypatch)
    result = execute(load_mission(REPO / "missions" / "course-D.yaml"), backend_name="sim", seed=4,
                     out_dir=tmp_path / "run")
    assert result.summary["result"] == "completed"
    run = tmp_path / "run"
    assert json.loads((run / CHECKPOINT_FILE).read_text(encoding="utf-8"))["reason"] == "step_completed"
    assert json.loads((run / SUMMARY_FILE).read_text(encoding="utf-8"))["result"] == "completed"
    assert names == []  # nor its observations (observations.csv/.json), atomic by rename alone
    assert (run / "observations.csv").is_file() and (run / "observations.json").is_file()
    assert not list(run.glob("*.tmp")) and not list(run.glob(".*.tmp"))


def test_the_dry_run_command_fsyncs_nothing_and_still_writes_the_report_files(tmp_path: Path,
                                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """The command adds pipe.yaml and job.json to the run directory: atomically, without an fsync."""
    from airo_mission import cli

    names = _fsynced_names(monkeypatch)
    code = cli.main(["dry-run", str(REPO / "missions" / "course-D.yaml"), "--quiet", "--operator", "ann",
                     "--out", str(tmp_path / "run")])
    assert code == 0
    assert (tmp_path / "run" / "pipe.yaml").is_file()
    assert json.loads((tmp_path / "run" / "job.json").read_text(encoding="utf-8")) == {"operator": "ann"}
    assert names == []


def test_a_real_time_session_fsyncs_checkpoints_and_summary(tmp_path: Path,
                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    loaded = load_mission(REPO / "missions" / "course-D.yaml")
    execute(loaded, backend_name="sim", seed=4, out_dir=tmp_path / "run")
    path = tmp_path / "run" / CHECKPOINT_FILE
    checkpoint = Checkpoint.from_json(json.loads(path.read_text(encoding="utf-8")), path)
    names = _fsynced_names(monkeypatch)
    write_checkpoint(tmp_path / "run", checkpoint)  # the default: durable
    write_checkpoint(tmp_path / "run", checkpoint, durable=False)
    assert names == [CHECKPOINT_FILE + ".tmp"]
    # a session on the wall clock: its checkpointer durable, its summary fsynced when it closes
    session = Session(loaded, backend_name="sim", seed=4, out_dir=tmp_path / "rt", clock=WallClock())
    runner = session.build()
    sinks = [getattr(sink, "__self__", None) for sink in runner._event_sinks]
    assert [s.durable for s in sinks if isinstance(s, Checkpointer)] == [True]
    names.clear()
    session._close(runner)
    assert SUMMARY_FILE + ".tmp" in names
    assert {n.split(".tmp")[0].lstrip(".").rsplit(".", 1)[0] for n in names if n.startswith(".observations")} \
        == {"observations.csv", "observations.json"}  # write_atomic's temporary names: .NAME.XXXX.tmp
