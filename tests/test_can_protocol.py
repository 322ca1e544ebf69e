"""The DBC protocol: CRC-8, counters, encode/decode resolution, enums and fault bits match the contracts."""

from __future__ import annotations

import math

import pytest

from airo_mission.backends.base import Command, FaultFlag, Mode
from airo_mission.backends.can.protocol import (
    COMMAND_ID,
    DRIVE_ID,
    FAULT_RESET_ID,
    HOST_TO_ROBOT_IDS,
    IMU_ID,
    JOINT_ID,
    ROBOT_TO_HOST_IDS,
    STATUS_ID,
    AliveCounter,
    Protocol,
    command_from_signals,
    command_signals,
    crc8_j1850,
    dbc_path,
    frame_crc,
    load_database,
)


@pytest.fixture(scope="module")
def protocol() -> Protocol:
    return Protocol()


def test_crc8_is_sae_j1850() -> None:
    # Published check values of CRC-8/SAE-J1850.
    assert crc8_j1850(b"123456789") == 0x4B
    assert crc8_j1850(b"") == 0x00


def test_crc_covers_the_identifier(protocol: Protocol) -> None:
    data = protocol.encode(JOINT_ID, {"Psi1": 1.0, "Psi2": 2.0}, 3)
    assert data[7] == frame_crc(JOINT_ID, data)
    assert frame_crc(DRIVE_ID, data) != data[7]


def test_every_message_has_counter_crc_and_cycle_time(protocol: Protocol) -> None:
    db = load_database()
    assert {m.frame_id for m in db.messages} == set(ROBOT_TO_HOST_IDS) | set(HOST_TO_ROBOT_IDS)
    for m in db.messages:
        names = [s.name for s in m.signals]
        assert "AliveCounter" in names and "Crc" in names
        crc = m.get_signal_by_name("Crc")
        assert (crc.start, crc.length) == (56, 8)
        assert m.length == 8
        if m.frame_id == FAULT_RESET_ID:  # an event message of the session start: no cycle
            assert m.cycle_time is None and m.send_type == "Event"
        else:
            assert m.cycle_time and m.cycle_time > 0
    assert protocol.cycle_time_s(COMMAND_ID) == pytest.approx(0.05)
    assert dbc_path().endswith("airo_robot.dbc")


def test_mode_choices_match_the_mode_enum() -> None:
    db = load_database()
    for name, sig in (("HostCommand", "Mode"), ("JointState", "ModeEcho")):
        choices = db.get_message_by_name(name).get_signal_by_name(sig).choices
        assert {int(k): str(v) for k, v in choices.items()} == {m.value: m.name for m in Mode}


def test_status_fault_bits_follow_faultflag() -> None:
    msg = load_database().get_message_by_name("RobotStatus")
    for flag, sig in (
        (FaultFlag.OVER_TORQUE, "FaultOverTorque"),
        (FaultFlag.SENSOR_RANGE, "FaultSensorRange"),
        (FaultFlag.WATCHDOG, "FaultWatchdog"),
        (FaultFlag.SUPPLY, "FaultSupply"),
    ):
        s = msg.get_signal_by_name(sig)
        assert s.length == 1 and (1 << s.start) == int(flag)


def test_resolutions_psi_and_odometry() -> None:
    db = load_database()
    joint = db.get_message_by_name("JointState")
    assert joint.get_signal_by_name("Psi1").scale <= 0.01
    assert joint.get_signal_by_name("Psi2").scale <= 0.01
    assert db.get_message_by_name("DriveState").get_signal_by_name("Odometry").scale <= 0.0001


def test_round_trip_within_half_a_step(protocol: Protocol) -> None:
    values = {
        JOINT_ID: {"Psi1": -34.4567, "Psi2": -46.0321, "Tau3": -1.0004, "ModeEcho": 1},
        DRIVE_ID: {"Odometry": 123.45678, "WheelSpeed": -0.0512, "MotorCurrent": 0.77},
        IMU_ID: {"RollAngle": -179.99, "RollRate": 12.34},
        STATUS_ID: {"FaultWatchdog": 1, "FirmwareState": 3, "SupplyVoltage": 24.0, "RobotTime": 1234.567},
    }
    db = load_database()
    for fid, signals in values.items():
        decoded = protocol.decode(fid, protocol.encode(fid, signals, 9))
        assert decoded["AliveCounter"] == 9
        msg = db.get_message_by_frame_id(fid)
        for name, value in signals.items():
            step = msg.get_signal_by_name(name).scale
            assert abs(decoded[name] - value) <= step / 2 + 1e-12, (name, decoded[name], value)


def test_encoding_saturates_instead_of_wrapping(protocol: Protocol) -> None:
    decoded = protocol.decode(JOINT_ID, protocol.encode(JOINT_ID, {"Psi1": 1e6, "Psi2": math.nan}, 0))
    assert decoded["Psi1"] == pytest.approx(327.67)
    assert decoded["Psi2"] == pytest.approx(327.67)  # a NaN reading is railed
    decoded = protocol.decode(COMMAND_ID, protocol.encode(COMMAND_ID, {"TorqueSetpoint": -99.0}, 0))
    assert decoded["TorqueSetpoint"] == pytest.approx(-20.48)


def test_command_round_trip(protocol: Protocol) -> None:
    cmd = Command(Mode.ANGLE, torque_nm=-1.0, angle_deg=-20.02, wheel_speed_mps=0.05, roll_rate_deg_s=-10.5)
    back = command_from_signals(protocol.decode(COMMAND_ID, protocol.encode(COMMAND_ID, command_signals(cmd), 15)))
    assert back.mode is Mode.ANGLE
    assert back.torque_nm == pytest.approx(-1.0)
    assert back.angle_deg == pytest.approx(-20.02)
    assert back.wheel_speed_mps == pytest.approx(0.05)
    assert back.roll_rate_deg_s == pytest.approx(-10.5)


def test_alive_counter_wraps_at_16() -> None:
    c = AliveCounter(14)
    assert [c.next() for _ in range(4)] == [14, 15, 0, 1]
