"""Lossless log of every CAN frame in and out of a run (BLF), and candump export.

BLF (python-can's ``BLFWriter``) keeps timestamps, direction (rx/tx), flags
and data exactly; the file is ``frames.blf`` in the run directory. The host
writes received frames when a tick takes them in and sent frames when they go
out, so the file order is the order the host acted on them (what
:mod:`airo_mission.backends.replay` relies on); timestamps are the bus's.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TextIO

import can

from airo_mission.errors import BackendError

__all__ = ["LOG_NAME", "FLUSH_INTERVAL_S", "FrameLog", "find_log", "read_frames", "export_candump"]

LOG_NAME = "frames.blf"


#: Longest stretch of frames held only in memory [s]: what a SIGKILL or crash can lose.
FLUSH_INTERVAL_S = 0.5


class FrameLog:
    """A BLF file written from any thread (the writer itself is not thread-safe).

    Every frame is logged on BLF channel 1 (one bus per run).

    Crash safety: python-can's ``BLFWriter`` keeps frames in memory until a
    128 KiB container fills and writes the real file header only at
    ``stop()``, so a killed run would leave an empty file. :meth:`flush` (done
    by :meth:`write` at least every ``flush_interval_s``, 0.5 s, shorter than
    the telemetry's 1 s) writes the buffered frames as a container, rewrites
    the header with the counts and times so far, and hands the bytes to the
    OS: after a SIGKILL the file is a complete BLF up to the last flush. (No
    fsync: a power cut may lose more, as for telemetry.)
    """

    def __init__(self, path: str | Path, *, flush_interval_s: float = FLUSH_INTERVAL_S) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._writer: can.BLFWriter | None = can.BLFWriter(str(self.path))
            self._writer.file.flush()  # the header is on disk from the start: a valid (empty) log
        except OSError as exc:
            raise BackendError(f"cannot write frame log {self.path}: {exc.strerror}") from None
        self._lock = threading.RLock()
        self.frames_written = 0
        self.flush_interval_s = flush_interval_s
        self._flushed_at_s = time.monotonic()

    def write(self, msg: can.Message) -> None:
        # BLF keeps channels as small numbers; python-can would read trailing
        # digits out of a channel *name* (``vcan0``, ``sil-4f2309``), which may not fit.
        msg.channel = 0
        with self._lock:
            if self._writer is not None:
                self._writer.on_message_received(msg)
                self.frames_written += 1
                if time.monotonic() - self._flushed_at_s >= self.flush_interval_s:
                    self.flush()

    def flush(self) -> None:
        """Write the buffered frames and an up-to-date header, so the file is a complete BLF now."""
        with self._lock:
            writer = self._writer
            if writer is None:
                return
            self._flushed_at_s = time.monotonic()
            try:
                # BLFWriter has no public flush: _flush() writes the buffered container and
                # the header rewrite mirrors BLFWriter.stop() (python-can 4.6).
                writer._flush()
                f = writer.file
                end = f.tell()
                f.seek(0)
                writer._write_header(end)
                f.seek(end)
                f.flush()
            except OSError as exc:
                raise BackendError(f"cannot write frame log {self.path}: {exc.strerror}") from None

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
        expected = _check_blf_size(reader, p)
        n = 0
        for msg in reader:
            n += 1
            yield msg
        if expected is not None and n < expected:
            raise BackendError(f"truncated frame log {p}: {n} of the {expected} frames its header records")
    except BackendError:
        raise
    except Exception as exc:  # python-can raises assorted errors on a damaged file
        raise BackendError(f"damaged frame log {p}: {type(exc).__name__}: {exc}") from None
    finally:
        reader.stop()


def _check_blf_size(reader: object, path: Path) -> int | None:
    """For a BLF log, the frame count its header records; BackendError if the file is shorter than the header says.

    :class:`FrameLog` rewrites the header at every flush, so a log cut short
    by a crash still matches its header; one that is shorter was truncated
    afterwards, and python-can's reader would silently stop at the cut.
    """
    if not isinstance(reader, can.BLFReader):
        return None
    actual = path.stat().st_size
    if actual < reader.file_size:
        raise BackendError(
            f"truncated frame log {path}: {actual} bytes of the {reader.file_size} its header records"
        )
    return int(reader.object_count)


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
