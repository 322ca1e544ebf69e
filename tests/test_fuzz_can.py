"""Property tests of CAN frame checking and decoding: any frame gets a counted verdict, nothing else escapes.

Arbitrary arbitration ids (standard and extended), DLCs, payloads and flags
go through the host's :class:`FrameChecker` and :class:`StateAssembler` (the
``can`` backend's receive path) and the robot's command check (the
emulator's); frames with a correct CRC are generated too, so decoding, the
counter rule and the range checks are reached. A log of arbitrary frames
replayed by the ``replay`` backend may only raise the project's errors.
"""

from __future__ import annotations

import math
from pathlib import Path

import can
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from airo_mission.backends.can.checks import FrameChecker, Verdict
from airo_mission.backends.can.protocol import (
    COMMAND_ID,
    ROBOT_TO_HOST_IDS,
    Protocol,
    command_from_signals,
    frame_crc,
)
from airo_mission.backends.can.state import StateAssembler
from airo_mission.backends.replay.backend import ReplayBackend
from airo_mission.errors import AiroMissionError, SensorFault

PROTOCOL = Protocol()
KNOWN = sorted(PROTOCOL.messages)


@st.composite
def frames(draw: st.DrawFn) -> can.Message:
    extended = draw(st.booleans())
    if draw(st.booleans()):
        fid = draw(st.sampled_from(KNOWN))
    else:
        fid = draw(st.integers(0, 0x1FFFFFFF if extended else 0x7FF))
    dlc = draw(st.integers(0, 15))
    n = draw(st.sampled_from([min(dlc, 8), 8, draw(st.integers(0, 64))]))
    data = bytearray(draw(st.binary(min_size=n, max_size=n)))
    if len(data) == 8 and draw(st.booleans()):
        data[7] = frame_crc(fid, data)  # a valid CRC, so the decoder and range checks run
    return can.Message(
        arbitration_id=fid,
        is_extended_id=extended,
        is_remote_frame=draw(st.booleans()) and draw(st.booleans()),
        is_error_frame=draw(st.booleans()) and draw(st.booleans()),
        is_fd=n > 8,
        dlc=dlc,
        data=bytes(data),
        check=False,
    )


def _in_range(fid: int, signals: dict[str, float]) -> bool:
    return all(
        lim.minimum - 1e-9 <= signals[lim.name] <= lim.maximum + 1e-9 for lim in PROTOCOL.range_checked[fid]
    )


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(frames(), max_size=25))
def test_host_receive_path_only_counts_bad_frames(msgs: list[can.Message]) -> None:
    checker = FrameChecker(PROTOCOL, ROBOT_TO_HOST_IDS, log_first=0, log_every=10**9)
    state = StateAssembler(0.05, 0.2, PROTOCOL.cycle_time_s(0x080))
    for k, msg in enumerate(msgs):
        result = checker.check(msg)
        assert isinstance(result.verdict, Verdict)
        if result.ok:
            assert result.signals is not None and _in_range(result.frame_id, result.signals)
            assert msg.arbitration_id in ROBOT_TO_HOST_IDS and not msg.is_extended_id
            assert all(math.isfinite(v) for v in result.signals.values())
        state.apply(result, 0.01 * k)
        try:
            frame = state.snapshot(0.01 * k)
        except SensorFault:
            continue
        assert frame.seq >= 0 and math.isfinite(frame.psi1_deg) and math.isfinite(frame.psi2_deg)
    assert sum(checker.stats.verdicts.values()) == len(msgs)
    assert checker.stats.accepted + checker.stats.rejected == len(msgs)


@settings(max_examples=150, deadline=None)
@given(st.lists(frames(), max_size=25))
def test_robot_command_path_only_counts_bad_frames(msgs: list[can.Message]) -> None:
    checker = FrameChecker(PROTOCOL, {COMMAND_ID}, log_first=0, log_every=10**9)
    for msg in msgs:
        result = checker.check(msg)
        if result.ok:
            assert result.signals is not None
            command = command_from_signals(result.signals)  # every accepted frame is a valid Command
            assert abs(command.torque_nm) <= 15 + 1e-9 and abs(command.wheel_speed_mps) <= 0.2 + 1e-9
    assert sum(checker.stats.verdicts.values()) == len(msgs)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(sorted(ROBOT_TO_HOST_IDS)), st.binary(min_size=8, max_size=8))
def test_a_frame_with_a_valid_crc_is_ok_or_rejected_for_a_named_reason(fid: int, payload: bytes) -> None:
    data = bytearray(payload)
    data[7] = frame_crc(fid, data)
    checker = FrameChecker(PROTOCOL, ROBOT_TO_HOST_IDS, log_first=0, log_every=10**9)
    msg = can.Message(arbitration_id=fid, is_extended_id=False, dlc=8, data=bytes(data))
    result = checker.check(msg)
    assert result.verdict in (Verdict.OK, Verdict.OUT_OF_RANGE)
    if result.verdict is Verdict.OUT_OF_RANGE:
        assert "outside" in result.detail
    # one bit flipped anywhere in bytes 0-6 always fails the CRC (CRC-8 detects single-bit errors)
    for bit in range(0, 56, 7):
        spoiled = bytearray(data)
        spoiled[bit // 8] ^= 1 << (bit % 8)
        again = FrameChecker(PROTOCOL, ROBOT_TO_HOST_IDS, log_first=0, log_every=10**9)
        assert again.check(can.Message(arbitration_id=fid, is_extended_id=False, dlc=8,
                                       data=bytes(spoiled))).verdict is Verdict.BAD_CRC


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(frames(), st.booleans()), min_size=1, max_size=30))
def test_replaying_a_log_of_arbitrary_frames_raises_only_project_errors(
    tmp_path: Path, msgs: list[tuple[can.Message, bool]]
) -> None:
    path = tmp_path / "frames.blf"
    path.unlink(missing_ok=True)
    writer = can.BLFWriter(str(path))
    for k, (msg, rx) in enumerate(msgs):
        msg.is_rx = rx

        msg.timestamp = 1000.0 + 0.01 * k
        if msg.is_fd or len(msg.data) > 8:
            msg.data = msg.data[:8]
            msg.is_fd = False
        msg.dlc = min(msg.dlc, 8) if msg.dlc <= 8 else len(msg.data)
        writer.on_message_received(msg)
    writer.stop()
    backend = ReplayBackend(path)
    try:
        backend.open()
        for _ in range(len(msgs) + 1):
            backend.send(command_from_signals({"Mode": 3, "TorqueSetpoint": 0, "AngleSetpoint": 0,
                                                "WheelSpeedSetpoint": 0, "RollRateSetpoint": 0}))
            backend.read()
    except AiroMissionError:
        pass
    finally:
        backend.close()


def test_a_short_logged_command_frame_is_a_backend_error(tmp_path: Path) -> None:
    path = tmp_path / "frames.blf"
    writer = can.BLFWriter(str(path))
    writer.on_message_received(can.Message(arbitration_id=COMMAND_ID, is_extended_id=False, is_rx=False,
                                           dlc=0, data=b"", timestamp=1.0))
    writer.stop()
    with pytest.raises(AiroMissionError):
        ReplayBackend(path).open()
