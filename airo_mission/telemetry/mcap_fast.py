"""The ``mcap`` writer's ``add_message`` for chunked files, without its per-message objects.

``Writer.add_message`` builds a ``Message`` record object and writes it field
by field through the chunk's ``RecordBuilder`` (start, five packed fields, the
data, a seek back for the length): ~6 µs a message, a third of what
``run.mcap`` costs a dry-run's tick. :class:`FastMessages` does the same
bookkeeping on the same writer (the statistics, the chunk's time range and
message index) and packs the record in one ``struct`` call, so the file is
the same byte for byte (tests/test_mcap_log.py compares the two).

It reaches into the writer's private state, so :meth:`FastMessages.of`
checks that state is shaped as expected (mcap 1.x's ``Writer``, chunked) and
gives None otherwise; the caller then uses ``add_message``.
"""

from __future__ import annotations

import io
import struct
from typing import Any

from mcap.opcode import Opcode
from mcap.records import MessageIndex

__all__ = ["FastMessages"]

#: opcode, record length, channel id, sequence, log time, publish time (the MCAP Message record's head)
_HEAD = struct.Struct("<BQHIQQ")
_HEAD_FIELDS = 22  # the record's length without its data: 2 + 4 + 8 + 8


class FastMessages:
    """Appends Message records to a ``mcap.writer.Writer``'s open chunk, as ``add_message`` does."""

    def __init__(self, writer: Any, stats: Any, chunk: Any) -> None:
        self._writer = writer
        self._stats = stats
        self._chunk = chunk
        self._maybe_finalize = writer._Writer__maybe_finalize_chunk

    @classmethod
    def of(cls, writer: Any) -> FastMessages | None:
        """The fast path for ``writer``, or None when its internals are not the ones this was written for."""
        stats = getattr(writer, "_Writer__statistics", None)
        chunk = getattr(writer, "_Writer__chunk_builder", None)
        record = getattr(chunk, "record_writer", None)
        wanted_stats = ("message_count", "message_start_time", "message_end_time", "channel_message_counts")
        wanted_chunk = ("num_messages", "message_start_time", "message_end_time", "message_indices")
        if (stats is None or chunk is None or not callable(getattr(writer, "_Writer__maybe_finalize_chunk", None))
                or not all(hasattr(stats, k) for k in wanted_stats) or not all(hasattr(chunk, k) for k in wanted_chunk)
                or not isinstance(getattr(record, "_buffer", None), io.BytesIO)):
            return None
        return cls(writer, stats, chunk)

    def add(self, channel_id: int, t_ns: int, data: bytes, sequence: int) -> None:
        """``writer.add_message(channel_id, log_time=t_ns, data=data, publish_time=t_ns, sequence=sequence)``."""
        stats, chunk = self._stats, self._chunk
        _widen_time_range(stats, stats.message_count, t_ns)
        stats.channel_message_counts[channel_id] += 1
        stats.message_count += 1
        _widen_time_range(chunk, chunk.num_messages, t_ns)
        index = chunk.message_indices.get(channel_id)
        if not index:
            index = chunk.message_indices[channel_id] = MessageIndex(channel_id=channel_id, records=[])
        buffer = chunk.record_writer._buffer  # the chunk builder makes a new one at every chunk
        index.records.append((t_ns, buffer.tell()))
        chunk.num_messages += 1
        buffer.write(_HEAD.pack(Opcode.MESSAGE, _HEAD_FIELDS + len(data), channel_id, sequence, t_ns, t_ns))
        buffer.write(data)
        self._maybe_finalize()


def _widen_time_range(record: Any, count: int, t_ns: int) -> None:
    """The file's statistics and the open chunk keep their messages' time range as ``add_message`` does."""
    if count == 0 or t_ns < record.message_start_time:
        record.message_start_time = t_ns
    if t_ns > record.message_end_time:
        record.message_end_time = t_ns
