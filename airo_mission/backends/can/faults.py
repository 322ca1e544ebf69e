"""A fault-injecting python-can bus: wraps any bus and spoils what passes through.

Used by tests and fault drills (``airo-mission emulate --inject ...``) to show
what the protocol checks and watchdogs do with a bad link. It is a real
:class:`can.BusABC`, so a :class:`can.Notifier`, the backend and the emulator
use it unchanged. Every random draw comes from a seeded numpy Generator, so a
drill is reproducible frame for frame (not in wall-clock timing).

Faults on frames *received* through the wrapper: loss (``drop_rate``), delay
(``delay_s``, kept in order), a flipped data bit so the CRC fails
(``corrupt_crc_rate``), a frozen alive counter with a valid CRC
(``stale_counter_rate``: the frame repeats the previous counter of its id),
extra frames with unknown ids (``unknown_id_rate`` per received frame).
Frames *sent* through the wrapper are lost with ``tx_drop_rate``. Faults act
only inside ``[start_s, start_s + duration_s)`` counted from the bus's creation,
and only on the ids in ``ids`` when given.
"""

from __future__ import annotations

import heapq
import time
from dataclasses import dataclass, fields
from typing import Any

import can
import numpy as np

from airo_mission.backends.can.protocol import COUNTER_MODULO, Protocol, frame_crc
from airo_mission.errors import ConfigError

__all__ = ["FaultPlan", "FaultyBus", "parse_fault_plan"]


@dataclass(frozen=True)
class FaultPlan:
    """What to spoil, how often, and when."""

    drop_rate: float = 0.0
    delay_s: float = 0.0
    corrupt_crc_rate: float = 0.0
    stale_counter_rate: float = 0.0
    unknown_id_rate: float = 0.0
    tx_drop_rate: float = 0.0
    start_s: float = 0.0
    duration_s: float = 1e9
    ids: frozenset[int] | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("drop_rate", "corrupt_crc_rate", "stale_counter_rate", "unknown_id_rate", "tx_drop_rate"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ConfigError(f"fault plan: {name} must be in [0, 1], got {value}")
        for name in ("delay_s", "start_s"):
            if getattr(self, name) < 0:
                raise ConfigError(f"fault plan: {name} must not be negative")
        if self.duration_s <= 0:
            raise ConfigError("fault plan: duration_s must be positive")


def parse_fault_plan(spec: str) -> FaultPlan:
    """``drop_rate=0.1,delay_s=0.03,ids=0x181+0x182`` into a FaultPlan (ConfigError if bad)."""
    known = {f.name for f in fields(FaultPlan)}
    values: dict[str, Any] = {}
    for item in filter(None, (s.strip() for s in spec.split(","))):
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or key not in known:
            raise ConfigError(f"fault plan: expected NAME=VALUE with NAME in {sorted(known)}, got '{item}'")
        try:
            if key == "ids":
                values[key] = frozenset(int(x, 0) for x in raw.split("+"))
            elif key == "seed":
                values[key] = int(raw)
            else:
                values[key] = float(raw)
        except ValueError:
            raise ConfigError(f"fault plan: '{raw}' is not a valid value for {key}") from None
    return FaultPlan(**values)


class FaultyBus(can.BusABC):
    """Wraps ``inner`` and applies a :class:`FaultPlan` to the frames going through it.

    Shutting the wrapper down shuts the inner bus down too.
    """

    #: First unknown id injected (0x7F0..0x7FF: outside the DBC).
    UNKNOWN_ID_BASE = 0x7F0

    def __init__(self, inner: can.BusABC, plan: FaultPlan, protocol: Protocol | None = None, **kwargs: Any) -> None:
        self.inner = inner
        self.plan = plan
        self.codec = protocol or Protocol()
        self._rng = np.random.default_rng(plan.seed)
        self._t0 = time.monotonic()
        self._held: list[tuple[float, int, can.Message]] = []  # (due, order, frame)
        self._order = 0
        self._pending: list[can.Message] = []
        self._last_counter: dict[int, int] = {}
        self.injected: dict[str, int] = {
            k: 0 for k in ("dropped", "delayed", "corrupted_crc", "stale_counter", "unknown_id", "tx_dropped")
        }
        super().__init__(channel=getattr(inner, "channel_info", "faulty"), **kwargs)
        self.channel_info = f"faulty({getattr(inner, 'channel_info', '?')})"

    def _active(self, frame_id: int | None = None) -> bool:
        t = time.monotonic() - self._t0
        if not self.plan.start_s <= t < self.plan.start_s + self.plan.duration_s:
            return False
        return frame_id is None or self.plan.ids is None or frame_id in self.plan.ids

    def _draw(self, rate: float) -> bool:
        return rate > 0.0 and bool(self._rng.random() < rate)

    def _spoil(self, msg: can.Message) -> list[can.Message]:
        """What the receiver gets instead of ``msg`` (zero, one or more frames)."""
        fid = msg.arbitration_id
        out: list[can.Message] = []
        if self._active() and self._draw(self.plan.unknown_id_rate):
            out.append(
                can.Message(
                    arbitration_id=self.UNKNOWN_ID_BASE + int(self._rng.integers(0, 16)),
                    data=bytes(self._rng.integers(0, 256, 8, dtype=np.uint8)),
                    is_extended_id=False,
                    timestamp=msg.timestamp,
                    channel=msg.channel,
                )
            )
            self.injected["unknown_id"] += 1
        if not self._active(fid):
            out.append(msg)
            return out
        if self._draw(self.plan.drop_rate):
            self.injected["dropped"] += 1
            return out
        data = bytearray(msg.data)
        known = fid in self.codec.messages and len(data) == 8
        if known and self._draw(self.plan.stale_counter_rate) and fid in self._last_counter:
            signals = self.codec.decode(fid, data)
            data = bytearray(self.codec.encode(fid, signals, self._last_counter[fid]))
            self.injected["stale_counter"] += 1
        elif known:
            self._last_counter[fid] = int(self.codec.decode(fid, data)["AliveCounter"]) % COUNTER_MODULO
        if data and self._draw(self.plan.corrupt_crc_rate):
            bit = int(self._rng.integers(0, 8 * min(len(data), 7)))
            data[bit // 8] ^= 1 << (bit % 8)
            if len(data) == 8 and frame_crc(fid, data) == data[7]:
                data[7] ^= 0xFF
            self.injected["corrupted_crc"] += 1
        msg.data = data
        out.append(msg)
        return out

    def _ready_frame(self, now_s: float) -> can.Message | None:
        """The next frame to hand out now: a spoiled frame waiting, else a held (delayed) one that is due.

        Split out of :meth:`_recv_internal` so the receive loop reads as wait, receive, spoil.
        """
        if self._pending:
            return self._pending.pop(0)
        if self._held and self._held[0][0] <= now_s:
            return heapq.heappop(self._held)[2]
        return None

    def _wait_s(self, deadline_s: float | None, now_s: float) -> float | None:
        """How long the inner bus may block: until the caller's deadline or the first held frame's due time."""
        wait_s = None if deadline_s is None else max(0.0, deadline_s - now_s)
        if self._held:
            until_due_s = self._held[0][0] - now_s
            wait_s = until_due_s if wait_s is None else min(wait_s, until_due_s)
        return wait_s

    def _take(self, msg: can.Message, now_s: float) -> None:
        """Spoil a received frame and queue what comes of it: held ``delay_s`` (in order) or ready at once."""
        frames = self._spoil(msg)
        if self.plan.delay_s > 0 and self._active(msg.arbitration_id):
            for frame in frames:
                self._order += 1
                heapq.heappush(self._held, (now_s + self.plan.delay_s, self._order, frame))
            self.injected["delayed"] += len(frames)
        else:
            self._pending.extend(frames)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        deadline_s = None if timeout is None else time.monotonic() + timeout
        while True:
            now_s = time.monotonic()
            ready = self._ready_frame(now_s)
            if ready is not None:
                return ready, False
            msg = self.inner.recv(timeout=self._wait_s(deadline_s, now_s))
            if msg is not None:
                self._take(msg, now_s)
                continue
            if deadline_s is not None and time.monotonic() >= deadline_s and not self._held_due():
                return None, False

    def _held_due(self) -> bool:
        return bool(self._held) and self._held[0][0] <= time.monotonic()

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if self._active(msg.arbitration_id) and self._draw(self.plan.tx_drop_rate):
            self.injected["tx_dropped"] += 1
            return
        self.inner.send(msg, timeout)

    def shutdown(self) -> None:
        super().shutdown()
        self.inner.shutdown()
