"""Lossless log of every CAN frame in and out of a run (BLF), and candump export.

BLF (python-can's ``BLFWriter``) keeps timestamps, direction (rx/tx), flags
and data exactly; the file is ``frames.blf`` in the run directory. The host
writes received frames when a tick takes them in and sent frames when they go
out, so the file order is the order the host acted on them (what
:mod:`airo_mission.backends.replay` relies on); timestamps are the bus's.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path
from typing import TextIO

import can

from airo_mission.errors import BackendError

__all__ = ["LOG_NAME", "FrameLog", "find_log", "read_frames", "export_candump"]

LOG_NAME = "frames.blf"


class FrameLog:
    """A BLF file written from any thread (the writer itself is not thread-safe).

    Every frame is logged on BLF channel 1 (one bus per run).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._writer: can.BLFWriter | None = can.BLFWriter(str(self.path))
        except OSError as exc:
            raise BackendError(f"cannot write frame log {self.path}: {exc.strerror}") from None
        self._lock = threading.RLock()
        self.frames_written = 0

    def write(self, msg: can.Message) -> None:
        # BLF keeps channels as small numbers; python-can would read trailing
        # digits out of a channel *name* (``vcan0``, ``sil-4f2309``), which may not fit.
        msg.channel = 0
        with self._lock:
            if self._writer is not None:
                self._writer.on_message_received(msg)
                self.frames_written += 1

    def close(self) -> None:
        """Flush and close (idempotent)."""
        with self._lock:
            writer, self._writer = self._writer, None
        if writer is not None:
            writer.stop()


def find_log(path: str | Path) -> Path:
    """The frame log of a run directory, or ``path`` itself when it is a log file."""
    p = Path(path)
    if p.is_dir():
        p = p / LOG_NAME
    if not p.is_file():
        raise BackendError(f"no CAN frame log at {p} (is this the run directory of a CAN run?)")
    return p


def read_frames(path: str | Path) -> Iterator[can.Message]:
    """Every frame of a log, in file order (BLF, or any format python-can reads)."""
    p = find_log(path)
    try:
        reader = can.LogReader(str(p))
    except OSError as exc:
        raise BackendError(f"cannot read frame log {p}: {exc.strerror}") from None
    except Exception as exc:  # struct.error, BLFParseError, ValueError ... on a damaged file
        raise BackendError(f"not a readable frame log {p}: {type(exc).__name__}: {exc}") from None
    try:
        yield from reader
    except Exception as exc:  # python-can raises assorted errors on a damaged file
        raise BackendError(f"damaged frame log {p}: {type(exc).__name__}: {exc}") from None
    finally:
        reader.stop()


def export_candump(path: str | Path, out: TextIO, channel: str = "can0") -> int:
    """Write a log as candump ``-L`` text (``(ts) can0 181#...``); returns the frame count.

    BLF stores channels as numbers; every frame goes out on ``channel``.
    """
    writer = can.CanutilsLogWriter(out, channel=channel)
    n = 0
    for msg in read_frames(path):
        msg.channel = channel
        writer.on_message_received(msg)
        n += 1
    out.flush()
    return n
