"""Replay logs that cannot be replayed: one line and exit 2 before any run starts (issue 19)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import can
import pytest
from can_helpers import run_sil, straight_mission, write_mission

from airo_mission.backends.can.framelog import FrameLog, read_frames
from airo_mission.cli import main


@pytest.fixture(scope="module")
def can_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A real CAN run (engine + emulator on python-can's virtual bus): (its run directory, its mission file)."""
    base = tmp_path_factory.mktemp("canrun")
    loaded = write_mission(base, straight_mission(0.04))
    result, _ = run_sil(loaded, base / "run")
    assert result.exit_code == 0
    return base / "run", base / "mission.yaml"


def _bad_logs(run_dir: Path, where: Path) -> dict[str, Path]:
    good = (run_dir / "frames.blf").read_bytes()
    logs = {
        "truncated.blf": good[: len(good) // 2],
        "random.blf": os.urandom(4096),
        "empty.blf": b"",
        "garbage.log": b"(1700000000.000000) can0 12G#zz\nhello world\n\x00\xff\xfe\n",
        "rx-only.log": b"(1700000000.000000) can0 181#0011223344556677\n" * 50,
    }
    out = {}
    for name, data in logs.items():
        (where / name).write_bytes(data)
        out[name] = where / name
    header_only = FrameLog(where / "header-only.blf")
    header_only.close()
    out["header-only.blf"] = where / "header-only.blf"
    return out


def test_a_good_log_replays(can_run: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    run_dir, mission = can_run
    assert main(["replay", str(run_dir), "--mission", str(mission), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["result"] == "completed"


def test_bad_logs_are_one_line_and_exit_2_before_any_run(
    can_run: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run_dir, mission = can_run
    for name, log in _bad_logs(run_dir, tmp_path).items():
        code = main(["replay", str(log), "--mission", str(mission), "--json", "--out", str(tmp_path / f"o-{name}")])
        captured = capsys.readouterr()
        lines = captured.err.strip().splitlines()
        assert code == 2, (name, captured.err)
        assert captured.out == "", name  # no faulted-run summary
        assert len(lines) == 1 and lines[0].startswith("airo-mission: error: "), (name, captured.err)
        assert "frame log" in lines[0] or "no host ticks" in lines[0], (name, lines[0])
        assert not (tmp_path / f"o-{name}").exists(), name  # no run directory either


def test_a_mission_whose_replay_log_is_bad_is_refused_by_run(can_run: tuple[Path, Path], tmp_path: Path) -> None:
    run_dir, _ = can_run
    logs = _bad_logs(run_dir, tmp_path)
    mission = tmp_path / "m.yaml"
    mission.write_text(f"version: 1\nname: r\nbackend:\n  replay: {{log_path: {logs['truncated.blf']}}}\nsteps:\n"
                       "  - straight: {distance_m: 0.1}\n")
    proc = subprocess.run(
        [sys.executable, "-m", "airo_mission.cli", "run", str(mission), "--out", str(tmp_path / "out")],
        cwd=tmp_path, capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "frame log" in proc.stderr
    assert not (tmp_path / "out").exists()


def test_a_resumed_runs_later_segments_are_refused_and_its_first_replays(tmp_path: Path) -> None:
    """The first segment starts at step 0; a later one starts at a checkpoint and would abort falsely."""
    from airo_mission.commands.replay import check_one_segment
    from airo_mission.errors import ConfigError

    run_dir = tmp_path / "run"
    run_dir.mkdir()
    for name in ("frames.part1.blf", "frames.blf"):
        (run_dir / name).write_bytes(b"x")
    with pytest.raises(ConfigError, match=r"resumed.*2 segments.*replay .*frames\.part1\.blf"):
        check_one_segment(run_dir)
    with pytest.raises(ConfigError, match="only the first starts at step 0"):
        check_one_segment(run_dir / "frames.blf")
    check_one_segment(run_dir / "frames.part1.blf")  # the first segment is fine
    single = tmp_path / "single"
    single.mkdir()
    (single / "frames.blf").write_bytes(b"x")
    check_one_segment(single)  # a run that was never resumed


@pytest.fixture(scope="module")
def long_can_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A real 6 s CAN run (engine + emulator on python-can's virtual bus): (its frames.blf, its mission file)."""
    base = tmp_path_factory.mktemp("longcanrun")
    loaded = write_mission(base, straight_mission(0.48))
    result, _ = run_sil(loaded, base / "run")
    assert result.exit_code == 0
    return base / "run" / "frames.blf", base / "mission.yaml"


def _cut(log: Path, out: Path, keep: Callable[[can.Message, float], bool]) -> Path:
    """A copy of ``log`` with only the frames ``keep(msg, t_from_first_frame_s)`` accepts."""
    frames = list(read_frames(log))
    t0 = frames[0].timestamp
    copy = FrameLog(out)
    for msg in frames:
        if keep(msg, msg.timestamp - t0):
            copy.write(msg)
    copy.close()
    return out


def _replay(log: Path, mission: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, dict, str]:
    code = main(["replay", str(log), "--mission", str(mission), "--json"])
    captured = capsys.readouterr()
    return code, json.loads(captured.out), captured.err


def test_replay_follows_the_logs_clock_through_holes(
    long_can_run: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """issue 29 item 3: a 1.15 s hole replayed as 'completed'; a log missing host commands invented an abort."""
    log, mission = long_can_run
    code, whole, err = _replay(log, mission, capsys)
    assert (code, whole["result"]) == (0, "completed") and "log gap" not in err  # a whole log has no gap

    no_host = _cut(log, tmp_path / "no-host.blf", lambda m, t: m.is_rx or not 1.5 <= t < 4.5)
    code, doc, err = _replay(no_host, mission, capsys)
    assert (code, doc["result"]) == (0, "completed"), doc["reason"]  # not "aborted: backoff_stalled"
    assert doc["steps"][0]["duration_s"] == pytest.approx(whole["steps"][0]["duration_s"], abs=0.11)
    assert re.search(r"log gap of [23]\.\d\d\d s", err) and "no host commands logged" in err and "closed on the log's clock" in err

    silent = _cut(log, tmp_path / "silent.blf", lambda m, t: not 3.0 <= t < 4.15)
    code, doc, err = _replay(silent, mission, capsys)
    assert doc["result"] == "faulted" and code == 3
    assert "stale" in doc["reason"] and "gap in the frame log" in doc["reason"]
    # from the last logged command before the hole to the first after it
    assert re.search(r"log gap of 1\.[12]\d\d s", err) and "stale-sensor fault" in err
