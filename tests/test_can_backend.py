"""The can backend on its own: bus configuration, no robot, staleness, registry entries."""

from __future__ import annotations

import time
from pathlib import Path

import can
import pytest
from can_helpers import straight_mission, write_mission

from airo_mission.backends.base import BackendContext
from airo_mission.backends.can.backend import CanBackend, open_bus
from airo_mission.backends.can.sil import SilCanBackend, build_sim, unique_channel
from airo_mission.backends.replay.backend import ReplayBackend
from airo_mission.errors import BackendError, SensorFault
from airo_mission.mission.model import CanOptions, ReplayOptions
from airo_mission.registry import BACKENDS, Registry
from airo_mission.robot.params import RobotParams


def test_bus_settings_from_python_can_configuration(monkeypatch: pytest.MonkeyPatch) -> None:
    channel = unique_channel("test-env")
    monkeypatch.setenv("CAN_INTERFACE", "virtual")
    monkeypatch.setenv("CAN_CHANNEL", channel)
    bus = open_bus(CanOptions())  # nothing in the mission: python-can's CAN_* variables
    try:
        assert isinstance(bus, can.interfaces.virtual.VirtualBus) and bus.channel_info == f"Virtual bus channel {channel}"
    finally:
        bus.shutdown()
    other = unique_channel("test-mission")
    bus = open_bus(CanOptions(channel=other))  # the mission's channel wins over CAN_CHANNEL
    try:
        assert other in bus.channel_info
    finally:
        bus.shutdown()


def test_unopenable_bus_is_a_backend_error(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(BackendError, match="cannot open CAN bus"):
        open_bus(CanOptions(interface="no-such-interface", channel="x"))


def test_no_robot_on_the_bus(tmp_path: Path) -> None:
    bus = can.Bus(interface="virtual", channel=unique_channel("test-empty"))
    backend = CanBackend(RobotParams(), bus=bus, run_dir=tmp_path, open_timeout_s=0.3)
    try:
        with pytest.raises(BackendError, match="no robot answering"):
            backend.open()
        backend.close()  # idempotent after a failed open
    finally:
        bus.shutdown()


def test_stale_data_raises_sensor_fault_after_the_timeout(tmp_path: Path) -> None:
    robot = RobotParams()
    backend = SilCanBackend(robot, build_sim(None, robot), sensor_timeout_s=0.2, run_dir=tmp_path)
    backend.open()
    try:
        frame = backend.read()
        assert frame.seq >= 0 and backend.simulated_time is False
        assert backend.emulator is not None
        backend.emulator.stop()  # the robot goes silent
        silent_at = time.monotonic()
        with pytest.raises(SensorFault, match="stale"):
            while True:
                backend.read()
                assert time.monotonic() - silent_at < 0.2 + 0.1, "no fault after the timeout"
                time.sleep(0.01)
        assert time.monotonic() - silent_at >= 0.15
    finally:
        backend.safe_stop()
        backend.safe_stop()  # idempotent, never raises
        backend.close()
        backend.close()


def test_registry_builds_can_and_replay_from_a_mission(tmp_path: Path) -> None:
    loaded = write_mission(tmp_path, straight_mission(0.1))
    registry = Registry(BACKENDS, "backend")
    can_cls = registry.get("can")
    assert can_cls is CanBackend
    ctx = BackendContext(loaded.mission, loaded.pipe, loaded.robot, CanOptions(interface="virtual"), run_dir=tmp_path)
    backend = can_cls.from_context(ctx)
    assert isinstance(backend, CanBackend) and backend.run_dir == tmp_path
    assert backend.sensor_timeout_s == loaded.mission.safety.sensor_timeout_s
    assert registry.get("replay") is ReplayBackend
    with pytest.raises(BackendError, match="no CAN frame log"):
        ReplayBackend.from_context(
            BackendContext(loaded.mission, None, loaded.robot, ReplayOptions(log_path=str(tmp_path / "x")))
        )
