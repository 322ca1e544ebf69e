"""Fault drills over the virtual bus: each fault has its documented outcome (docs/can-protocol.md).

Tolerated faults let the mission complete; the others fault within two ticks
of the sensor timeout. Either way the last command frame is BRAKE and the
telemetry of every tick is on disk. Short missions keep each drill at ~2 s.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from can_helpers import (
    COURSE_A_QUICK,
    log_facts,
    run_sil,
    straight_mission,
    telemetry_rows,
    write_mission,
)

from airo_mission.backends.base import Mode
from airo_mission.backends.can.faults import FaultPlan
from airo_mission.backends.can.protocol import DRIVE_ID, IMU_ID, JOINT_ID
from airo_mission.backends.replay.backend import ReplayBackend
from airo_mission.engine.session import execute

TIMEOUT_S = 0.2
PERIOD_S = 0.05


def _common(result, backend, run_dir: Path):  # type: ignore[no-untyped-def]
    facts = log_facts(run_dir)
    assert facts.commands and facts.commands[-1][1] is Mode.BRAKE, "the last command frame must be BRAKE"
    assert telemetry_rows(run_dir) == result.summary["ticks"] > 0  # telemetry intact
    assert (run_dir / "events.jsonl").read_text().strip()
    return facts


@pytest.mark.parametrize(
    ("name", "host", "robot"),
    [
        ("loss_10pct", FaultPlan(drop_rate=0.1, tx_drop_rate=0.1, seed=11), None),
        ("delay_20ms", FaultPlan(delay_s=0.02), None),
        ("unknown_ids", FaultPlan(unknown_id_rate=1.0, seed=3), None),
    ],
)
def test_tolerated_faults_complete(tmp_path: Path, name: str, host: FaultPlan, robot: FaultPlan | None) -> None:
    loaded = write_mission(tmp_path, straight_mission(0.16))
    run_dir = tmp_path / name
    result, backend = run_sil(loaded, run_dir, host_faults=host, robot_faults=robot)
    assert result.result == "completed", result.summary["reason"]
    facts = _common(result, backend, run_dir)
    stats = backend.link_stats()
    if name == "loss_10pct":
        assert stats["lost_frames"] > 0
    if name == "unknown_ids":
        assert stats["verdicts"]["unknown_id"] == facts.verdicts["unknown_id"] > 20


def _fault_onset(facts, ids) -> float:  # type: ignore[no-untyped-def]
    return min(facts.last_good_rx[i] for i in ids)


@pytest.mark.parametrize(
    ("name", "plan"),
    [
        ("crc", FaultPlan(corrupt_crc_rate=1.0, start_s=0.6, ids=frozenset({JOINT_ID}))),
        ("counter", FaultPlan(stale_counter_rate=1.0, start_s=0.6, ids=frozenset({JOINT_ID}))),
    ],
)
def test_corrupted_frames_fault_within_two_ticks(tmp_path: Path, name: str, plan: FaultPlan) -> None:
    loaded = write_mission(tmp_path, straight_mission(0.4))
    run_dir = tmp_path / name
    result, backend = run_sil(loaded, run_dir, host_faults=plan)
    assert result.result == "faulted", result.summary["reason"]
    assert "JointState stale" in result.summary["reason"]
    facts = _common(result, backend, run_dir)
    first_brake = next(t for t, mode in facts.commands if mode is Mode.BRAKE)
    assert first_brake - facts.last_good_rx[JOINT_ID] <= TIMEOUT_S + 2 * PERIOD_S
    verdict = "bad_crc" if name == "crc" else "counter_repeat"
    assert backend.link_stats()["verdicts"][verdict] >= 3
    # Offline, the same log faults the same way (staleness judged on log timestamps).
    replay = execute(loaded, backend=ReplayBackend(run_dir), record=False)
    assert replay.result == "faulted" and "JointState stale" in replay.summary["reason"]
    assert abs(replay.summary["ticks"] - result.summary["ticks"]) <= 1


def test_half_the_frames_lost_faults(tmp_path: Path) -> None:
    loaded = write_mission(tmp_path, straight_mission(0.4))
    run_dir = tmp_path / "loss50"
    plan = FaultPlan(drop_rate=0.5, tx_drop_rate=0.5, seed=7)
    result, backend = run_sil(loaded, run_dir, host_faults=plan)
    assert result.result == "faulted", result.summary["reason"]
    assert "stale" in result.summary["reason"] or "WATCHDOG" in result.summary["reason"]
    facts = _common(result, backend, run_dir)
    if "stale" in result.summary["reason"]:
        first_brake = next(t for t, mode in facts.commands if mode is Mode.BRAKE)
        assert first_brake - _fault_onset(facts, (JOINT_ID, DRIVE_ID, IMU_ID)) <= TIMEOUT_S + 2 * PERIOD_S


@pytest.mark.slow
def test_emulator_stopping_mid_tbranch_faults(tmp_path: Path) -> None:
    loaded = write_mission(tmp_path, COURSE_A_QUICK)
    run_dir = tmp_path / "silent"
    # The tee is at 0.5 m: the robot goes silent during the T-branch step.
    result, backend = run_sil(loaded, run_dir, emulator_options={"stop_at_odometry_m": 0.45})
    assert result.result == "faulted", result.summary["reason"]
    assert "stale" in result.summary["reason"]
    fault = next(e for e in result.events if e["event"] == "fault")
    assert fault["state"].startswith("step1_")  # in the T-branch step
    facts = _common(result, backend, run_dir)
    first_brake = next(t for t, mode in facts.commands if mode is Mode.BRAKE)
    assert first_brake - max(facts.last_good_rx.values()) <= TIMEOUT_S + 2 * PERIOD_S
