"""The robot firmware's fault register: faults latch until a FaultReset clears them, cause gone.

What a drive does (CiA 402's "fault" state and "fault reset" control word,
in spirit): a fault bit is set when its cause appears and stays set after
the cause went; the host clears it explicitly, and only a bit whose cause
is gone is cleared. The watchdog is the exception that proves the rule: its
cause is a silent host, and the reset frame is the host talking, so a reset
always clears it. Used by the emulator (docs/can-protocol.md, "Session start").
"""

from __future__ import annotations

from airo_mission.backends.base import FaultFlag

__all__ = ["FaultLatch", "RESET_SIGNALS"]

#: FaultReset's signals, in FaultFlag's bit layout
RESET_SIGNALS = (
    (FaultFlag.OVER_TORQUE, "ClearOverTorque"),
    (FaultFlag.SENSOR_RANGE, "ClearSensorRange"),
    (FaultFlag.WATCHDOG, "ClearWatchdog"),
    (FaultFlag.SUPPLY, "ClearSupply"),
)


class FaultLatch:
    """Latched and active fault bits; ``reset`` clears what it may."""

    __slots__ = ("latched", "active")

    def __init__(self) -> None:
        self.latched = FaultFlag.NONE  # reported until a FaultReset clears it
        self.active = FaultFlag.NONE  # the causes present in the newest reading

    def observe(self, active: FaultFlag) -> FaultFlag:
        """The causes present now (never WATCHDOG); they latch. Returns the latched bits."""
        self.active = active & ~FaultFlag.WATCHDOG
        self.latched |= self.active
        return self.latched

    def trip_watchdog(self) -> bool:
        """Latch WATCHDOG; True when it was not latched yet (a new trip)."""
        new = not self.latched & FaultFlag.WATCHDOG
        self.latched |= FaultFlag.WATCHDOG
        return new

    def reset(self, signals: dict[str, float]) -> tuple[FaultFlag, FaultFlag]:
        """A FaultReset frame's signals: (asked, cleared); a bit whose cause is present stays latched."""
        asked = FaultFlag.NONE
        for flag, name in RESET_SIGNALS:
            if signals.get(name):
                asked |= flag
        cleared = asked & self.latched & ~self.active
        self.latched &= ~cleared
        return asked, cleared
