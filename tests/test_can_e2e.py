"""End to end over CAN: a course mission against the emulator on python-can's virtual bus.

One real-time run (~12 s) is shared: it must match the dry-run of the same
mission and seed, its log must decode with cantools' own command, and its
replay must reproduce its detections exactly.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from can_helpers import (
    COURSE_A_QUICK,
    log_facts,
    run_sil,
    telemetry_rows,
    transitions,
    write_mission,
)

from airo_mission.backends.base import Mode
from airo_mission.backends.can.protocol import dbc_path
from airo_mission.backends.replay.backend import ReplayBackend
from airo_mission.cli import main
from airo_mission.engine.session import RunResult, execute
from airo_mission.telemetry.rows import without_run_columns

pytestmark = pytest.mark.slow

SEED = 1
PERIOD_S = 0.05


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    root = tmp_path_factory.mktemp("can-e2e")
    loaded = write_mission(root, COURSE_A_QUICK)
    dry = execute(loaded, backend_name="sim", seed=SEED, record=False)
    live, backend = run_sil(loaded, root / "run", seed=SEED)
    return {"root": root, "loaded": loaded, "dry": dry, "live": live, "backend": backend}


def _detections(result: RunResult) -> list[dict[str, object]]:
    return [d for step in result.summary["steps"] for d in step["detections"]]


def test_can_run_matches_the_dry_run(runs: dict[str, object]) -> None:
    dry, live = runs["dry"], runs["live"]
    assert isinstance(dry, RunResult) and isinstance(live, RunResult)
    assert dry.result == "completed"
    assert live.result == dry.result, live.summary["reason"]
    assert transitions(live) == transitions(dry)
    assert [s["result"] for s in live.summary["steps"]] == [s["result"] for s in dry.summary["steps"]]
    dry_det, live_det = _detections(dry), _detections(live)
    assert len(live_det) == len(dry_det) >= 1
    for a, b in zip(live_det, dry_det, strict=True):
        assert abs(float(a["t_s"]) - float(b["t_s"])) <= PERIOD_S + 1e-9  # within one tick
    # The emulator phase-locked to the host: commands land mid-period, far from its steps.
    offsets = sorted(list(runs["backend"].emulator_stats.command_offsets_ms)[10:])  # type: ignore[attr-defined]
    assert 15.0 < offsets[len(offsets) // 2] < 35.0  # the median, once locked
    stats = runs["backend"].link_stats()  # type: ignore[attr-defined]
    assert stats["rejected"] == 0 and stats["accepted"] >= 3.5 * live.summary["ticks"] * 0.95  # 3 frames a tick + a heartbeat every 2


def test_frame_log_holds_every_frame_and_ends_braked(runs: dict[str, object]) -> None:
    live = runs["live"]
    assert isinstance(live, RunResult) and live.run_dir is not None
    facts = log_facts(live.run_dir)
    stats = runs["backend"].link_stats()  # type: ignore[attr-defined]
    assert facts.rx_frames == stats["received"]
    assert len(facts.commands) == stats["commands_sent"] >= live.summary["ticks"]
    assert facts.commands[-1][1] is Mode.BRAKE
    assert telemetry_rows(live.run_dir) == live.summary["ticks"]
    link = json.loads((live.run_dir / "can_link.json").read_text())
    assert link["logged"] == facts.rx_frames + len(facts.commands)


def test_export_log_decodes_with_cantools(runs: dict[str, object], tmp_path: Path) -> None:
    live = runs["live"]
    assert isinstance(live, RunResult) and live.run_dir is not None
    out = tmp_path / "frames.log"
    assert main(["export-log", str(live.run_dir), "--format", "candump", "-o", str(out)]) == 0
    text = out.read_text()
    n_frames = len(text.splitlines())
    assert n_frames == log_facts(live.run_dir).rx_frames + len(log_facts(live.run_dir).commands)
    decoded = subprocess.run(
        [sys.executable, "-m", "cantools", "decode", "--single-line", dbc_path()],
        input=text,
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    ).stdout
    lines = decoded.splitlines()
    assert "Unknown frame" not in decoded
    assert len(lines) == n_frames
    names = {line.split("::", 1)[1].split("(", 1)[0].strip() for line in lines}
    assert names == {"RobotStatus", "HostCommand", "JointState", "DriveState", "ImuState"}


def test_replay_reproduces_detections_exactly(runs: dict[str, object], tmp_path: Path) -> None:
    live, loaded = runs["live"], runs["loaded"]
    assert isinstance(live, RunResult) and live.run_dir is not None
    out = tmp_path / "replay"
    replay = execute(loaded, backend=ReplayBackend(live.run_dir), out_dir=out)  # type: ignore[arg-type]
    assert replay.result == live.result
    assert _detections(replay) == _detections(live)
    assert transitions(replay) == transitions(live)
    # Tick for tick the same frames, states and commands.
    assert without_run_columns((out / "telemetry.csv").read_text().splitlines()) == without_run_columns(
        (live.run_dir / "telemetry.csv").read_text().splitlines())  # each run has its own run_id


def test_replay_command_tries_another_detector(runs: dict[str, object], capsys: pytest.CaptureFixture[str]) -> None:
    live = runs["live"]
    assert isinstance(live, RunResult) and live.run_dir is not None
    mission = str(Path(runs["root"]) / "mission.yaml")  # type: ignore[arg-type]
    assert main(["replay", str(live.run_dir), "--mission", mission, "--json"]) == 0
    same = json.loads(capsys.readouterr().out)
    assert same["result"] == "completed"
    assert [s["detections"] for s in same["steps"]] == [s["detections"] for s in live.summary["steps"]]
    # A far higher threshold on the same recorded data: no detection at contact
    # loss (only, if at all, later, when the recorded traverse swings the joint).
    main(["replay", str(live.run_dir), "--mission", mission, "--json",
          "--detector", "moving_average:threshold_deg=40,min_samples=10"])
    other = json.loads(capsys.readouterr().out)
    first_live = live.summary["steps"][1]["detections"][0]["t_s"]
    assert all(d["t_s"] > first_live for s in other["steps"] for d in s["detections"])
    assert other["steps"][1]["detections"] != live.summary["steps"][1]["detections"]
