"""The robot's fault bits in words: what each one means and what the operator does about it.

One table, used wherever a fault reaches a person: the engine's fault reason
(``robot reports faults: WATCHDOG (…)``), the CAN session start (latched
faults before a run) and docs/operating.md ("Faults the robot reports"), so
an operator never reads a Python enum repr. Pure data: no CAN stack, no
physics imported.
"""

from __future__ import annotations

from dataclasses import dataclass

from airo_mission.backends.base import FaultFlag

__all__ = ["FaultText", "FAULT_TEXT", "fault_names", "describe_faults", "advise_faults"]


@dataclass(frozen=True)
class FaultText:
    """One fault bit: its name, what it means, what to do, and when a reset can clear it."""

    name: str
    meaning: str
    action: str
    clears_when: str


FAULT_TEXT: dict[FaultFlag, FaultText] = {
    FaultFlag.OVER_TORQUE: FaultText(
        "OVER_TORQUE",
        "the middle joint's torque went over its continuous limit",
        "the head pressed too hard or the joint jammed: hold, jog back a few cm, check the head is free",
        "once the joint torque is back under the limit",
    ),
    FaultFlag.SENSOR_RANGE: FaultText(
        "SENSOR_RANGE",
        "a joint potentiometer read outside its range or not a number",
        "check the potentiometer connectors and cable; do not drive while a sensor stays out of range",
        "once both potentiometers read inside their range",
    ),
    FaultFlag.WATCHDOG: FaultText(
        "WATCHDOG",
        "no host command came for 0.2 s, so the robot braked itself",
        "expected after a run ended or was stopped; during a run: check the CAN cable and the host",
        "always (the reset frame is the host talking again)",
    ),
    FaultFlag.SUPPLY: FaultText(
        "SUPPLY",
        "the supply voltage left its range",
        "charge or change the battery, check the tether and its connectors",
        "once the supply voltage is back in range",
    ),
}


_BY_BIT = {int(flag): text for flag, text in FAULT_TEXT.items()}


def _text(bit: int) -> FaultText | None:
    return _BY_BIT.get(1 << bit)


def fault_names(flags: int) -> list[str]:
    """The names of the bits set in ``flags`` (unknown bits as ``bit N``), lowest bit first."""
    names = []
    for bit in range(8):
        if flags & (1 << bit):
            text = _text(bit)
            names.append(text.name if text is not None else f"bit {bit}")
    return names


def describe_faults(flags: int) -> str:
    """``WATCHDOG (no host command came for 0.2 s, …)`` per bit set, ``; ``-joined ("none" for 0)."""
    if not flags:
        return "none"
    parts = []
    for bit in range(8):
        if not flags & (1 << bit):
            continue
        text = _text(bit)
        parts.append(f"{text.name} ({text.meaning})" if text is not None else f"bit {bit} (not in this protocol)")
    return "; ".join(parts)


def advise_faults(flags: int) -> list[str]:
    """One line per bit set: name, meaning, what to do, when a fault reset can clear it."""
    lines = []
    for bit in range(8):
        if not flags & (1 << bit):
            continue
        text = _text(bit)
        if text is None:
            lines.append(f"bit {bit}: not in this protocol; ask the robot's maintainer")
        else:
            lines.append(f"{text.name}: {text.meaning}; {text.action}. A fault reset clears it: {text.clears_when}.")
    return lines
