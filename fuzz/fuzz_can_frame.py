"""Fuzz target: CAN frame checking and decoding, host side and robot side.

The bytes become a sequence of frames (arbitration id, extended/remote/error
flags, DLC, payload; optionally with a correct CRC so decoding and the range
checks are reached) fed to the host's :class:`FrameChecker` and
:class:`StateAssembler` (what the ``can`` and ``replay`` backends run) and to
the robot's command check + ``command_from_signals`` (what the emulator
runs). Every frame must get a verdict that is counted; a frame judged OK
must have every signal inside its DBC range; the only exception allowed out
of a snapshot is :class:`~airo_mission.errors.SensorFault`.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _harness  # noqa: E402

with _harness.instrumented(__name__):
    import can

    from airo_mission.backends.can.checks import FrameChecker, Verdict
    from airo_mission.backends.can.protocol import (
        COMMAND_ID,
        ROBOT_TO_HOST_IDS,
        Protocol,
        command_from_signals,
        frame_crc,
    )
    from airo_mission.backends.can.state import StateAssembler
    from airo_mission.errors import SensorFault

PROTOCOL = Protocol()
KNOWN_IDS = sorted(PROTOCOL.messages)
RANGE_EPS = 1e-9


def frames_from_bytes(data: bytes) -> list[can.Message]:
    """Decode the fuzzer's bytes into frames: 4 header bytes each, then the payload."""
    out: list[can.Message] = []
    i = 0
    while i + 4 <= len(data) and len(out) < 64:
        flags, id_hi, id_lo, dlc = data[i], data[i + 1], data[i + 2], data[i + 3]
        i += 4
        extended = bool(flags & 1)
        if flags & 2:  # a protocol id (most interesting)
            fid = KNOWN_IDS[id_lo % len(KNOWN_IDS)]
        elif extended:
            fid = ((id_hi << 8 | id_lo) * 0x1F3D) & 0x1FFFFFFF
        else:
            fid = (id_hi << 8 | id_lo) & 0x7FF
        n = min(dlc & 0x0F, 8) if not flags & 0x40 else dlc & 0x3F  # 0x40: CAN FD sized payload
        payload = bytearray(data[i : i + n])
        i += n
        if flags & 4 and len(payload) == 8:  # fix up the CRC so decoding runs
            payload[7] = frame_crc(fid, payload)
        out.append(
            can.Message(
                arbitration_id=fid,
                is_extended_id=extended,
                is_remote_frame=bool(flags & 8),
                is_error_frame=bool(flags & 16),
                is_fd=bool(flags & 0x40),
                dlc=dlc & 0x0F if not flags & 0x40 else len(payload),
                data=bytes(payload),
                check=False,
            )
        )
    return out


def check_frames(frames: list[can.Message]) -> None:
    host = FrameChecker(PROTOCOL, ROBOT_TO_HOST_IDS, log_first=0, log_every=10**9)
    robot = FrameChecker(PROTOCOL, {COMMAND_ID}, log_first=0, log_every=10**9)
    state = StateAssembler(0.05, 0.2, PROTOCOL.cycle_time_s(0x080))
    for k, msg in enumerate(frames):
        result = host.check(msg)
        assert isinstance(result.verdict, Verdict)
        if result.ok:
            assert result.signals is not None
            for lim in PROTOCOL.range_checked[result.frame_id]:
                value = result.signals[lim.name]
                assert lim.minimum - RANGE_EPS <= value <= lim.maximum + RANGE_EPS, (lim.name, value)
        state.apply(result, 0.01 * k)
        try:
            frame = state.snapshot(0.01 * k)
        except SensorFault:
            pass
        else:
            assert frame.seq >= 0
        cmd = robot.check(msg)
        if cmd.ok and cmd.signals is not None:
            command_from_signals(cmd.signals)
    assert sum(host.stats.verdicts.values()) == len(frames)
    assert sum(robot.stats.verdicts.values()) == len(frames)


def test_one_input(data: bytes) -> None:
    check_frames(frames_from_bytes(data))


if __name__ == "__main__":
    _harness.main("can_frame", test_one_input)
