"""The CAN commands: emulate (real time, short), export-log, replay options, run with the emulator."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import can
import pytest
from can_helpers import log_facts, straight_mission

from airo_mission.backends.base import Command, FaultFlag, Mode
from airo_mission.backends.can.backend import CanBackend
from airo_mission.backends.can.framelog import FrameLog
from airo_mission.backends.can.protocol import COMMAND_ID, JOINT_ID, Protocol
from airo_mission.backends.can.sil import unique_channel
from airo_mission.cli import main
from airo_mission.commands.replay import parse_detector
from airo_mission.errors import ConfigError
from airo_mission.robot.params import RobotParams


def test_emulate_serves_a_host_then_exits_0(capsys: pytest.CaptureFixture[str]) -> None:
    channel = unique_channel("test-emulate")
    host_bus = can.Bus(interface="virtual", channel=channel)  # before the emulator: no frame missed
    codes: list[int] = []
    emulator = threading.Thread(
        target=lambda: codes.append(
            main(["emulate", "--interface", "virtual", "--channel", channel, "--duration-s", "1.6", "--json"])
        )
    )
    emulator.start()
    backend = CanBackend(RobotParams(), bus=host_bus)
    try:
        backend.open()
        odometry = []
        for _ in range(12):
            odometry.append(backend.read().odometry_m)
            backend.send(Command(Mode.TORQUE, torque_nm=-1.0, wheel_speed_mps=0.08))
            time.sleep(0.05)
        time.sleep(0.4)  # no commands for longer than the robot's 0.2 s watchdog
        braked = backend.read()
    finally:
        backend.close()
        host_bus.shutdown()
    emulator.join(5.0)
    assert codes == [0]
    stats = json.loads(capsys.readouterr().out)
    assert stats["stopped_by"] == "duration"
    assert stats["commands_received"] >= 10
    assert stats["watchdog_trips"] == 1  # the host stopped before the emulator did
    assert odometry[-1] > odometry[0] + 0.03  # the robot drove on the commands
    assert braked.faults & FaultFlag.WATCHDOG and braked.mode is Mode.BRAKE
    assert braked.wheel_speed_mps == 0.0


@pytest.mark.parametrize(
    "argv",
    [
        ["emulate", "--interface", "virtual", "--channel", "x", "--duration-s", "-1"],
        ["emulate", "--interface", "no-such-interface", "--channel", "x", "--duration-s", "1"],
        ["emulate", "--interface", "virtual", "--channel", "x", "--inject", "drop_rate=7"],
        ["emulate", "--interface", "virtual", "--channel", "x", "--pipe", "no/such/pipe.yaml"],
        ["emulate", "--interface", "virtual", "--channel", "x", "--mission", "/no/such/mission.yaml"],
        ["export-log", "/no/such/run"],
        ["replay", "/no/such/run", "--mission", "/no/such/mission.yaml"],
    ],
)
def test_bad_input_exits_2_without_traceback(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.strip()


def test_export_log_writes_candump_to_stdout(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = Protocol()
    log = FrameLog(tmp_path / "frames.blf")
    log.write(can.Message(timestamp=1_700_000_001.5, arbitration_id=JOINT_ID, data=p.encode(JOINT_ID, {}, 1), is_extended_id=False))
    log.write(
        can.Message(timestamp=1_700_000_001.6, arbitration_id=COMMAND_ID, data=p.encode(COMMAND_ID, {"Mode": 3}, 2),
                    is_extended_id=False, is_rx=False)
    )
    log.close()
    assert main(["export-log", str(tmp_path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2
    assert lines[0].startswith("(1700000001.500000) can0 181#") and lines[0].endswith(" R")
    # byte 0 = mode 3 | counter 2 << 4
    assert lines[1].startswith("(1700000001.600000) can0 100#23") and lines[1].endswith(" T")


def test_detector_option_parsing() -> None:
    assert parse_detector("moving_average:threshold_deg=0.8,min_samples=10") == {
        "moving_average": {"threshold_deg": 0.8, "min_samples": 10}
    }
    assert parse_detector("cusum") == {"cusum": {}}
    with pytest.raises(ConfigError):
        parse_detector(":threshold_deg=1")
    with pytest.raises(ConfigError):
        parse_detector("moving_average:threshold_deg")


def test_run_with_emulator_writes_a_can_run_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mission = tmp_path / "m.yaml"
    mission.write_text(straight_mission(0.12), encoding="utf-8")
    out = tmp_path / "run"
    assert main(["run", str(mission), "--backend", "can", "--emulate", "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["result"] == "completed"
    assert (out / "frames.blf").is_file() and (out / "summary.json").is_file()
    assert log_facts(out).commands[-1][1] is Mode.BRAKE


def test_run_with_emulator_is_only_for_the_can_backend(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mission = tmp_path / "m.yaml"
    mission.write_text(straight_mission(0.12), encoding="utf-8")
    assert main(["run", str(mission), "--backend", "sim", "--emulate"]) == 2
    assert "--emulate" in capsys.readouterr().err
