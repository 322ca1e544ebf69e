"""The AIRo-5.2 CAN protocol: the shipped DBC, frame encoding, alive counters and CRC-8.

The DBC (``airo_robot.dbc``, read with cantools) is the single source of the
frame layout; this module adds what a DBC cannot say: every frame ends with a
4-bit alive counter (signal ``AliveCounter``) and a CRC-8 in byte 7 (signal
``Crc``). The CRC is **SAE J1850** (polynomial 0x1D, init 0xFF, final XOR
0xFF, no reflection; check value 0x4B for ``b"123456789"``), computed over the
11-bit identifier as two little-endian bytes followed by data bytes 0-6, so a
frame copied to the wrong identifier fails its check too (like AUTOSAR E2E's
data id).

Encoding saturates each signal at what its bits can carry (a real ADC or
setpoint register saturates too); the receiver's range check then sees the
out-of-range value instead of a wrapped one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from typing import Any, cast

import cantools
from cantools.database.can import Database, Message

from airo_mission.backends.base import Command, Mode

__all__ = [
    "DBC_RESOURCE",
    "STATUS_ID",
    "COMMAND_ID",
    "FAULT_RESET_ID",
    "HOST_TO_ROBOT_IDS",
    "JOINT_ID",
    "DRIVE_ID",
    "IMU_ID",
    "ROBOT_TO_HOST_IDS",
    "COUNTER_MODULO",
    "crc8_j1850",
    "frame_crc",
    "dbc_path",
    "load_database",
    "Protocol",
    "AliveCounter",
    "command_signals",
    "command_from_signals",
]

DBC_RESOURCE = "airo_robot.dbc"

STATUS_ID = 0x080
COMMAND_ID = 0x100
FAULT_RESET_ID = 0x101  # session start only: clear latched faults (docs/can-protocol.md, "Session start")
JOINT_ID = 0x181
DRIVE_ID = 0x182
IMU_ID = 0x183
ROBOT_TO_HOST_IDS = frozenset({STATUS_ID, JOINT_ID, DRIVE_ID, IMU_ID})
HOST_TO_ROBOT_IDS = frozenset({COMMAND_ID, FAULT_RESET_ID})

COUNTER_MODULO = 16  # 4-bit alive counters
CRC_BYTE = 7

# --------------------------------------------------------------------- CRC-8


def _crc_table(poly: int) -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ poly) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


_J1850 = _crc_table(0x1D)


def crc8_j1850(data: bytes | bytearray, init: int = 0xFF) -> int:
    """CRC-8 SAE J1850 (poly 0x1D, init 0xFF, final XOR 0xFF)."""
    crc = init
    table = _J1850
    for byte in data:
        crc = table[crc ^ byte]
    return crc ^ 0xFF


def frame_crc(frame_id: int, data: bytes | bytearray) -> int:
    """The CRC byte of a frame: over the id (2 bytes, little-endian) and bytes 0-6."""
    return crc8_j1850(bytes((frame_id & 0xFF, (frame_id >> 8) & 0xFF)) + bytes(data[:CRC_BYTE]))


# --------------------------------------------------------------------- DBC


def dbc_path() -> str:
    """File-system path of the shipped DBC (for ``cantools decode`` and other tools)."""
    return str(resources.files("airo_mission.backends.can") / DBC_RESOURCE)


def load_database() -> Database:
    """The shipped DBC, parsed by cantools (strict: overlapping signals are errors)."""
    text = (resources.files("airo_mission.backends.can") / DBC_RESOURCE).read_text()
    db = cantools.database.load_string(text, database_format="dbc", strict=True)
    assert isinstance(db, Database)
    return db


@dataclass(frozen=True)
class _SignalLimits:
    name: str
    lo: float  # what the bits can carry
    hi: float
    minimum: float  # the DBC's physical range
    maximum: float


def _limits(message: Message) -> tuple[_SignalLimits, ...]:
    out = []
    for sig in message.signals:
        if sig.is_signed:
            raw_lo, raw_hi = -(1 << (sig.length - 1)), (1 << (sig.length - 1)) - 1
        else:
            raw_lo, raw_hi = 0, (1 << sig.length) - 1
        a = raw_lo * sig.scale + sig.offset
        b = raw_hi * sig.scale + sig.offset
        lo, hi = min(a, b), max(a, b)
        minimum = lo if sig.minimum is None else float(sig.minimum)
        maximum = hi if sig.maximum is None else float(sig.maximum)
        out.append(_SignalLimits(sig.name, lo, hi, minimum, maximum))
    return tuple(out)


class Protocol:
    """Encoder/decoder of the robot's frames, built once from the DBC."""

    def __init__(self, database: Database | None = None) -> None:
        self.database = database if database is not None else load_database()
        self.messages: dict[int, Message] = {m.frame_id: m for m in self.database.messages}
        self.limits: dict[int, tuple[_SignalLimits, ...]] = {
            fid: _limits(m) for fid, m in self.messages.items()
        }
        #: Signals checked against their physical range on receipt (not counter/CRC).
        self.range_checked: dict[int, tuple[_SignalLimits, ...]] = {
            fid: tuple(s for s in lim if s.name not in ("AliveCounter", "Crc"))
            for fid, lim in self.limits.items()
        }

    def cycle_time_s(self, frame_id: int) -> float:
        """``GenMsgCycleTime`` of a message in seconds."""
        cycle_ms = self.messages[frame_id].cycle_time
        if not cycle_ms:
            raise ValueError(f"message 0x{frame_id:03X} has no GenMsgCycleTime")
        return cycle_ms / 1000.0

    def encode(self, frame_id: int, signals: dict[str, float], counter: int) -> bytes:
        """Data bytes of one frame: signals saturated to their bits, counter, CRC.

        NaN saturates to the top of the range (a railed sensor), so the
        receiver's range check rejects it.
        """
        message = self.messages[frame_id]
        values: dict[str, Any] = {}
        for lim in self.limits[frame_id]:
            if lim.name == "AliveCounter":
                values[lim.name] = counter % COUNTER_MODULO
            elif lim.name == "Crc":
                values[lim.name] = 0
            else:
                value = float(signals.get(lim.name, 0.0))
                if math.isnan(value):
                    value = lim.hi
                values[lim.name] = min(max(value, lim.lo), lim.hi)
        data = bytearray(message.encode(values, scaling=True, strict=False, padding=False))
        data[CRC_BYTE] = frame_crc(frame_id, data)
        return bytes(data)

    def decode(self, frame_id: int, data: bytes | bytearray) -> dict[str, float]:
        """Scaled signal values (choices as integers); no range check (see checks.py)."""
        decoded = self.messages[frame_id].decode(bytes(data), decode_choices=False, scaling=True)
        return cast(dict[str, float], decoded)  # numbers only: choices are not decoded


class AliveCounter:
    """The 4-bit counter a sender increments once per transmitted frame of one message."""

    __slots__ = ("value",)

    def __init__(self, start: int = 0) -> None:
        self.value = start % COUNTER_MODULO

    def next(self) -> int:
        """The counter for the frame being sent now, then advance."""
        value = self.value
        self.value = (value + 1) % COUNTER_MODULO
        return value


def command_signals(command: Command) -> dict[str, float]:
    """HostCommand signal values of a :class:`Command`."""
    return {
        "Mode": int(command.mode),
        "TorqueSetpoint": command.torque_nm,
        "AngleSetpoint": command.angle_deg,
        "WheelSpeedSetpoint": command.wheel_speed_mps,
        "RollRateSetpoint": command.roll_rate_deg_s,
    }


def command_from_signals(signals: dict[str, float]) -> Command:
    """The :class:`Command` a decoded HostCommand frame carries."""
    return Command(
        mode=Mode(int(signals["Mode"])),
        torque_nm=signals["TorqueSetpoint"],
        angle_deg=signals["AngleSetpoint"],
        wheel_speed_mps=signals["WheelSpeedSetpoint"],
        roll_rate_deg_s=signals["RollRateSetpoint"],
    )
