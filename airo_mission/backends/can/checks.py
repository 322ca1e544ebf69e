"""Validation of every received frame: a bad frame is counted and logged, never a crash.

Checks, in order: error/remote frame, known id (and the right direction),
length, CRC-8, alive-counter continuity, physical range of every signal. A
frame passes only if all hold. Counter rules (per message id, 4 bits): a step
of 1 is normal; a step of 2..15 is accepted and counts ``step - 1`` frames as
lost; a step of 0 (the same counter again) is a repeated or frozen frame and
is rejected. The first frame of an id is accepted as it comes.
"""

from __future__ import annotations

import enum
import logging
from collections import Counter
from collections.abc import Collection
from dataclasses import dataclass, field

import can

from airo_mission.backends.can.protocol import COUNTER_MODULO, Protocol, frame_crc

__all__ = ["Verdict", "CheckResult", "CheckStats", "FrameChecker"]

log = logging.getLogger("airo_mission.can")

_RANGE_EPS = 1e-9


class Verdict(enum.Enum):
    """Outcome of checking one frame."""

    OK = "ok"
    IGNORED = "ignored"
    ERROR_FRAME = "error_frame"
    UNKNOWN_ID = "unknown_id"
    WRONG_DIRECTION = "wrong_direction"
    BAD_LENGTH = "bad_length"
    BAD_CRC = "bad_crc"
    COUNTER_REPEAT = "counter_repeat"
    OUT_OF_RANGE = "out_of_range"


@dataclass(frozen=True, slots=True)
class CheckResult:
    verdict: Verdict
    frame_id: int
    signals: dict[str, float] | None = None
    lost: int = 0  # frames of this id missing before this one (from the counter)
    detail: str = ""

    @property
    def ok(self) -> bool:
        return self.verdict is Verdict.OK


@dataclass
class CheckStats:
    """Counts of every verdict and of frames lost (inferred from counters)."""

    verdicts: Counter[str] = field(default_factory=Counter)
    lost_frames: int = 0
    counter_gaps: int = 0

    @property
    def accepted(self) -> int:
        return self.verdicts[Verdict.OK.value]

    @property
    def rejected(self) -> int:
        return sum(n for k, n in self.verdicts.items() if k not in (Verdict.OK.value, Verdict.IGNORED.value))

    def as_dict(self) -> dict[str, object]:
        return {
            "accepted": self.accepted,
            "rejected": self.rejected,
            "lost_frames": self.lost_frames,
            "counter_gaps": self.counter_gaps,
            "verdicts": dict(sorted(self.verdicts.items())),
        }


class FrameChecker:
    """Checks frames of the ids one side receives (the host: robot→host messages).

    ``ignore_ids`` are expected but not for this side (a bus that echoes our
    own frames, like udp_multicast): counted as ``ignored``, not as bad.
    """

    def __init__(
        self,
        protocol: Protocol,
        accept_ids: Collection[int],
        *,
        ignore_ids: Collection[int] = (),
        log_first: int = 10,
        log_every: int = 100,
    ) -> None:
        self.protocol = protocol
        self.accept_ids = frozenset(accept_ids)
        self.ignore_ids = frozenset(ignore_ids)
        self.stats = CheckStats()
        self._last_counter: dict[int, int] = {}
        self._log_first = log_first
        self._log_every = log_every

    def reset_counters(self) -> None:
        """Forget counter history (after a link outage, the next frame starts afresh)."""
        self._last_counter.clear()

    def forget_counter(self, frame_id: int) -> None:
        """Forget one id's counter (an event message, or a sender that started a new session)."""
        self._last_counter.pop(frame_id, None)

    def check(self, msg: can.Message) -> CheckResult:
        """Check one frame; the verdict is counted (and logged when bad)."""
        result = self._check(msg)
        self.stats.verdicts[result.verdict.value] += 1
        if not result.ok and result.verdict is not Verdict.IGNORED:
            self._log(result)
        return result

    def _check(self, msg: can.Message) -> CheckResult:
        """The first failing check, in the module's order: the frame's form, then its content.

        Split in two so each half stays readable (and under the complexity cap):
        the form needs no state, the content moves the per-id counter.
        """
        fault = self._form_fault(msg)
        if fault is not None:
            return fault
        return self._check_content(msg.arbitration_id, msg.data)

    def _form_fault(self, msg: can.Message) -> CheckResult | None:
        """None when the frame is well formed for this side (kind, id, direction, length, CRC), else why not.

        Stateless on purpose: a malformed frame must not touch the counter history.
        """
        fid = msg.arbitration_id
        if msg.is_error_frame or msg.is_remote_frame:
            return CheckResult(Verdict.ERROR_FRAME, fid)
        message = self.protocol.messages.get(fid)
        if message is None or msg.is_extended_id:
            return CheckResult(Verdict.UNKNOWN_ID, fid, detail=f"id 0x{fid:X}")
        if fid in self.ignore_ids and not msg.is_extended_id:
            return CheckResult(Verdict.IGNORED, fid)
        if fid not in self.accept_ids:
            return CheckResult(Verdict.WRONG_DIRECTION, fid, detail=message.name)
        data = msg.data
        if msg.dlc != message.length or len(data) != message.length:
            return CheckResult(
                Verdict.BAD_LENGTH, fid, detail=f"{message.name}: dlc {msg.dlc}, expected {message.length}"
            )
        crc = frame_crc(fid, data)
        if crc != data[7]:
            return CheckResult(
                Verdict.BAD_CRC, fid, detail=f"{message.name}: crc 0x{data[7]:02X}, expected 0x{crc:02X}"
            )
        return None

    def _check_content(self, fid: int, data: bytes | bytearray) -> CheckResult:
        """Counter continuity and signal ranges of a well-formed frame (it moves the counter on).

        Only called after :meth:`_form_fault` passed: the id is known and the CRC good.
        """
        name = self.protocol.messages[fid].name
        signals = self.protocol.decode(fid, data)
        counter = int(signals["AliveCounter"])
        last = self._last_counter.get(fid)
        lost = 0
        if last is not None:
            step = (counter - last) % COUNTER_MODULO
            if step == 0:
                return CheckResult(
                    Verdict.COUNTER_REPEAT, fid, detail=f"{name}: counter {counter} again"
                )
            lost = step - 1
        for lim in self.protocol.range_checked[fid]:
            value = signals[lim.name]
            if not (lim.minimum - _RANGE_EPS <= value <= lim.maximum + _RANGE_EPS):
                # A frame that passed its CRC still moves the counter on.
                self._last_counter[fid] = counter
                return CheckResult(
                    Verdict.OUT_OF_RANGE,
                    fid,
                    detail=f"{name}.{lim.name} = {value:g} outside [{lim.minimum:g}, {lim.maximum:g}]",
                )
        self._last_counter[fid] = counter
        if lost:
            self.stats.lost_frames += lost
            self.stats.counter_gaps += 1
        return CheckResult(Verdict.OK, fid, signals, lost)

    def _log(self, result: CheckResult) -> None:
        n = self.stats.verdicts[result.verdict.value]
        if n <= self._log_first or n % self._log_every == 0:
            log.warning(
                "bad CAN frame 0x%03X: %s %s (%d of this kind so far)",
                result.frame_id,
                result.verdict.value,
                result.detail,
                n,
            )
