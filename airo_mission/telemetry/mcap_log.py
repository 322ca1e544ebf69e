"""``run.mcap``: the run's channels (``/telemetry``, ``/events``, ``/state``) in an MCAP file, as it goes.

MCAP is what ROS 2 records and Foxglove opens. The file is written with the
pure-Python ``mcap`` writer in small chunks: a chunk is closed and flushed
to the OS every :data:`FLUSH_EVERY_ROWS` rows (1 s at 50 ms ticks) and at
the end, so a SIGKILL loses at most about a second, like ``telemetry.csv``;
what is on disk reads with ``NonSeekingReader`` up to the last whole chunk
(LIBRARY-NOTES.md, "MCAP after a crash": the writers' default 1 MiB chunk
would lose the whole run). The summary section is written when the run ends
(the ``run_ended`` event), after which the seeking ``make_reader`` reads it too.

A resumed run cannot append to a finished MCAP file: the session sets the
first part aside as ``run.part1.mcap`` (as it does ``frames.blf``; the
``resumed`` event lists it) and the resumed run writes a new ``run.mcap``;
``export-log RUN_DIR --format mcap`` rebuilds one whole file from
``telemetry.csv`` and ``events.jsonl``.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path
from typing import IO, Any

from mcap.writer import CompressionType, Writer

from airo_mission.telemetry.channels import (
    EVENTS_TOPIC,
    SCHEMAS,
    STATE_TOPIC,
    TELEMETRY_TOPIC,
    TOPICS,
    StateTracker,
    encode,
    row_json,
    row_message,
    time_ns,
)
from airo_mission.telemetry.rows import TelemetryRow

__all__ = ["McapLog", "MCAP_FILE", "FLUSH_EVERY_ROWS", "write_mcap"]

MCAP_FILE = "run.mcap"
#: rows per chunk: 20 ticks = 1 s of telemetry at risk after a SIGKILL
FLUSH_EVERY_ROWS = 20
#: never reached by a second of rows (~8 kB): chunks are closed by the row count
_CHUNK_BYTES = 1 << 20


class _Channels:
    """A started MCAP writer with the three channels registered."""

    def __init__(self, stream: IO[bytes], mission: str = "") -> None:
        self.writer = Writer(stream, chunk_size=_CHUNK_BYTES, compression=CompressionType.ZSTD)
        self.writer.start(profile="", library="airo_mission")
        self.ids: dict[str, int] = {}
        for topic in TOPICS:
            name, schema = SCHEMAS[topic]
            sid = self.writer.register_schema(name=name, encoding="jsonschema", data=encode(schema))
            self.ids[topic] = self.writer.register_channel(
                topic=topic, message_encoding="json", schema_id=sid, metadata={"mission": mission})
        self.seq = dict.fromkeys(TOPICS, 0)

    def add(self, topic: str, t_ns: int, message: dict[str, Any]) -> None:
        self.add_encoded(topic, t_ns, encode(message))

    def add_encoded(self, topic: str, t_ns: int, data: bytes) -> None:
        seq = self.seq[topic] = self.seq[topic] + 1
        self.writer.add_message(self.ids[topic], log_time=t_ns, data=data, publish_time=t_ns, sequence=seq)


class McapLog:
    """An observer writing ``run.mcap`` in a run directory."""

    def __init__(self, run_dir: Path, *, flush_every: int = FLUSH_EVERY_ROWS) -> None:
        self.path = run_dir / MCAP_FILE
        self.flush_every = flush_every
        self._file: IO[bytes] | None = open(self.path, "wb")  # noqa: SIM115 - closed at run_ended / close()
        self._out = _Channels(self._file)
        self._state = StateTracker()
        self._since_flush = 0
        self._last_ns = 0
        self.rows = 0

    def row(self, row: TelemetryRow) -> None:
        if self._file is None:
            return
        t_ns = self._last_ns = time_ns(row.t_s, self._last_ns)
        self._out.add_encoded(TELEMETRY_TOPIC, t_ns, row_json(row))
        self.rows += 1
        self._since_flush += 1
        if self._since_flush >= self.flush_every:
            self.flush()

    def event(self, record: dict[str, Any]) -> None:
        if self._file is None:
            return
        t_ns = self._last_ns = time_ns(record.get("t_s"), self._last_ns)
        self._out.add(EVENTS_TOPIC, t_ns, record)
        state = self._state.event(record)
        if state is not None:
            self._out.add(STATE_TOPIC, t_ns, state)
        if record.get("event") == "run_ended":
            self.close()

    def flush(self) -> None:
        """Close the open chunk and hand it to the OS (what a SIGKILL cannot take back)."""
        if self._file is not None:
            self._out.writer.flush()
            self._since_flush = 0

    def close(self) -> None:
        """Write the summary section and close the file (idempotent)."""
        f, self._file = self._file, None
        if f is not None:
            try:
                self._out.writer.finish()
            finally:
                f.close()


def write_mcap(path: Path, rows: Iterable[TelemetryRow], events: Iterable[dict[str, Any]],
               mission: str = "") -> int:
    """An MCAP file of recorded rows and events, merged in time order; claimed atomically. Messages written."""
    tmp = path.with_name(path.name + ".tmp")
    state = StateTracker()
    try:
        with open(tmp, "wb") as f:
            out = _Channels(f, mission)
            pending = list(events)
            i = 0
            for row in rows:
                while i < len(pending) and _t(pending[i]) <= row.t_s:
                    _add_event(out, state, pending[i])
                    i += 1
                out.add(TELEMETRY_TOPIC, time_ns(row.t_s), row_message(row))
            for e in pending[i:]:
                _add_event(out, state, e)
            out.writer.finish()
            n = sum(out.seq.values())
            f.flush()
            os.fsync(f.fileno())
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return n


def _t(e: dict[str, Any]) -> float:
    t = e.get("t_s")
    return float(t) if isinstance(t, int | float) and not isinstance(t, bool) else float("-inf")


def _add_event(out: _Channels, state: StateTracker, e: dict[str, Any]) -> None:
    t_ns = time_ns(e.get("t_s"))
    out.add(EVENTS_TOPIC, t_ns, e)
    s = state.event(e)
    if s is not None:
        out.add(STATE_TOPIC, t_ns, s)
