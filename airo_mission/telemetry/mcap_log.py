"""``run.mcap``: the run's channels (``/telemetry``, ``/events``, ``/state``) in an MCAP file, as it goes.

MCAP is what ROS 2 records and Foxglove opens. The file is written with the
pure-Python ``mcap`` writer in small chunks: a chunk is closed and flushed
to the OS every :data:`FLUSH_EVERY_ROWS` rows (1 s at 50 ms ticks) in real
time, every :data:`DRY_RUN_FLUSH_EVERY_ROWS` in a dry-run (~20 ms of wall time
at its speed), and at the end, so a SIGKILL loses at most about a second of
wall time, like ``telemetry.csv``;
what is on disk reads with ``NonSeekingReader`` up to the last whole chunk
(LIBRARY-NOTES.md, "MCAP after a crash": the writers' default 1 MiB chunk
would lose the whole run). The summary section is written when the run ends
(the ``run_ended`` event), after which the seeking ``make_reader`` reads it too.
All of this happens off the tick: on a writer thread in real time, in blocks
of a chunk's rows in a dry-run; the tick only queues (``McapLog``). Only the
``mcap`` library's public ``Writer`` is used.

A resumed run cannot append to a finished MCAP file: the session sets the
first part aside as ``run.part1.mcap`` (as it does ``frames.blf``; the
``resumed`` event lists it) and the resumed run writes a new ``run.mcap``;
``export-log RUN_DIR --format mcap`` rebuilds one whole file from
``telemetry.csv`` and ``events.jsonl``.
"""

from __future__ import annotations

import os
import threading
import time
from collections import deque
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
    time_ns,
)
from airo_mission.telemetry.rows import TelemetryRow

__all__ = ["McapLog", "MCAP_FILE", "FLUSH_EVERY_ROWS", "DRY_RUN_FLUSH_EVERY_ROWS", "write_mcap"]

MCAP_FILE = "run.mcap"
#: rows per chunk: 20 ticks = 1 s of telemetry at risk after a SIGKILL
FLUSH_EVERY_ROWS = 20
#: a dry-run's rows per chunk: at ~1000 simulated seconds a wall second, 400 rows are ~20 ms of wall time
#: at risk; a chunk per simulated second would close ~1000 small chunks a second (a tenth of the run's CPU)
DRY_RUN_FLUSH_EVERY_ROWS = 400
#: a dry-run hands its rows to the writer this many at a time (~0.1 ms on one tick, never a chunk's worth)
BLOCK_ROWS = 20
#: never reached by a second of rows (~8 kB): chunks are closed by the row count
_CHUNK_BYTES = 1 << 20


class _Channels:
    """A started MCAP writer with the three channels registered.

    Each channel's metadata names the mission and the run (``run_id``) and the
    segment the file holds (a live file: ``segment``, one; a file rebuilt by
    ``export-log``: ``segments``, all of the run's), so every message of the
    file, as every row of telemetry.csv and every event, says which run it is.
    """

    def __init__(self, stream: IO[bytes], mission: str = "", run: dict[str, str] | None = None) -> None:
        self.writer = Writer(stream, chunk_size=_CHUNK_BYTES, compression=CompressionType.ZSTD)
        self.writer.start(profile="", library="airo_mission")
        self.ids: dict[str, int] = {}
        for topic in TOPICS:
            name, schema = SCHEMAS[topic]
            sid = self.writer.register_schema(name=name, encoding="jsonschema", data=encode(schema))
            self.ids[topic] = self.writer.register_channel(
                topic=topic, message_encoding="json", schema_id=sid, metadata={"mission": mission, **(run or {})})
        self.seq = dict.fromkeys(TOPICS, 0)
        self._row_channel = self.ids[TELEMETRY_TOPIC]

    def add(self, topic: str, t_ns: int, message: dict[str, Any]) -> None:
        self.add_encoded(topic, t_ns, encode(message))

    def add_encoded(self, topic: str, t_ns: int, data: bytes) -> None:
        seq = self.seq[topic] = self.seq[topic] + 1
        self.writer.add_message(self.ids[topic], log_time=t_ns, data=data, publish_time=t_ns, sequence=seq)

    def add_row(self, t_ns: int, data: bytes) -> None:
        """One ``/telemetry`` message (every tick): :meth:`add_encoded` without the topic look-ups."""
        seq = self.seq[TELEMETRY_TOPIC] = self.seq[TELEMETRY_TOPIC] + 1
        self.writer.add_message(self._row_channel, log_time=t_ns, data=data, publish_time=t_ns, sequence=seq)


class McapLog:
    """An observer writing ``run.mcap`` in a run directory, never message by message on the tick.

    The tick only hands the row (or event) over: encoding a row as JSON
    (~1 µs with telemetry.csv's formats), adding it to the chunk through
    the public ``Writer.add_message`` (~6 µs) and compressing the chunk cost
    more than the engine's own tick (bench/bench_engine.py). In real time
    (``threaded=True``) a writer thread does that work: the tick has a 50 ms
    deadline and the thread the rest of the period. A simulated-time run
    (``threaded=False``: dry-runs) has no deadline and no idle time for a
    thread to use, where a thread would only add hand-offs and hold the GIL
    in bursts: there the rows and events wait in a list and are written as
    one block of :data:`BLOCK_ROWS` rows (a tick's cost stays ~0.1 ms), which
    leaves on disk exactly what writing each at once would have left (a chunk
    reaches the OS only when it is closed, every ``flush_every`` rows). Order is kept (one
    queue, one writer). The thread's queue is bounded, so a writer that
    falls behind slows the run rather than losing rows or growing without
    limit. A write error (disk full) is kept and raised on the tick thread at
    the next row, event or :meth:`close`, where a recorder failure has always surfaced.
    """

    #: rows and events the writer may lag behind by (500 s of ticks) before the tick waits
    QUEUE_LIMIT = 10_000
    #: how often the writer looks at the queue: 2 ticks' rows per look, a SIGKILL loses ≤ 0.1 s more
    POLL_S = 0.1

    def __init__(self, run_dir: Path, *, flush_every: int = FLUSH_EVERY_ROWS, threaded: bool = True,
                 mission: str = "", run_id: str = "", segment: int = 0) -> None:
        self.path = run_dir / MCAP_FILE
        self.flush_every = flush_every
        self._file: IO[bytes] | None = open(self.path, "wb")  # noqa: SIM115 - closed at run_ended / close()
        self._out = _Channels(self._file, mission, {"run_id": run_id, "segment": str(segment)})
        self._state = StateTracker()
        self._since_flush = 0
        self._last_ns = 0
        self._error: BaseException | None = None
        self._failed = False
        self._queue: deque[tuple[int, Any] | None] = deque()
        self._wake = threading.Event()
        self._thread: threading.Thread | None = None
        #: a dry-run's rows and events waiting for their block (``threaded=False``)
        self._block: list[tuple[int, Any]] = []
        self._block_rows = 0
        self._open = True
        if threaded:
            self._thread = threading.Thread(target=self._write_all, name="run.mcap writer", daemon=True)
            self._thread.start()

    # ------------------------------------------------------------ tick thread
    def row(self, row: TelemetryRow) -> None:
        if not self._open:
            return
        self._raise_error()
        if self._thread is not None:
            self._put((_ROW, row))
            return
        self._block.append((_ROW, row))
        self._block_rows += 1
        if self._block_rows >= BLOCK_ROWS:
            self._write_block()

    def event(self, record: dict[str, Any]) -> None:
        if not self._open:
            return
        self._raise_error()
        if self._thread is not None:
            self._put((_EVENT, record))
        else:
            self._block.append((_EVENT, record))
        if record.get("event") == "run_ended":
            self.close()

    def close(self) -> None:
        """Write what is queued, the summary section, and close the file (idempotent)."""
        was_open, self._open = self._open, False
        thread, self._thread = self._thread, None
        if thread is not None:
            self._queue.append(None)
            self._wake.set()
            thread.join()
        elif was_open:
            if self._block:
                self._write_block()
            self._finish()
        self._raise_error()

    def _put(self, item: tuple[int, Any]) -> None:
        """Queue for the writer: a deque append (no lock, no wake-up: the writer polls)."""
        while len(self._queue) >= self.QUEUE_LIMIT and self._thread is not None and self._thread.is_alive():
            self._wake.set()
            time.sleep(0.001)  # the writer is behind by QUEUE_LIMIT messages: wait rather than lose one
        self._queue.append(item)

    def _write_block(self) -> None:
        """Without the thread (a simulated-time run has no deadline to protect): the waiting block, now."""
        block, self._block, self._block_rows = self._block, [], 0
        try:
            for kind, payload in block:
                self._write_item(kind, payload)
        except BaseException:
            self._failed = True
            self._open = False
            self._finish()
            raise

    def _raise_error(self) -> None:
        error, self._error = self._error, None
        if error is not None:
            raise error

    # ------------------------------------------------------------ writer thread
    def _write_all(self) -> None:
        """Every POLL_S, write what the ticks queued (waking the writer per row would cost each tick)."""
        try:
            while True:
                self._wake.wait(self.POLL_S)
                self._wake.clear()
                while self._queue:
                    item = self._queue.popleft()
                    if item is None:
                        return
                    self._write_item(*item)
        except BaseException as exc:  # noqa: BLE001 - handed to the tick thread, which stops the run
            self._error, self._failed = exc, True
            self._drain()
        finally:
            self._finish()

    def _write_item(self, kind: int, payload: Any) -> None:
        if kind == _ROW:
            self._write_row(payload)
        else:
            self._write_event(payload)

    def _write_row(self, row: TelemetryRow) -> None:
        t_ns = self._last_ns = time_ns(row.t_s, self._last_ns)
        self._out.add_row(t_ns, row_json(row))
        self._since_flush += 1
        if self._since_flush >= self.flush_every:
            self._flush_chunk()

    def _write_event(self, record: dict[str, Any]) -> None:
        t_ns = self._last_ns = time_ns(record.get("t_s"), self._last_ns)
        self._out.add(EVENTS_TOPIC, t_ns, record)
        state = self._state.event(record)
        if state is not None:
            self._out.add(STATE_TOPIC, t_ns, state)

    def _flush_chunk(self) -> None:
        """Close the open chunk and hand it to the OS (what a SIGKILL cannot take back)."""
        self._out.writer.flush()
        self._since_flush = 0

    def _drain(self) -> None:
        """After a write error: take what is queued until close, so the tick never waits on a full queue."""
        while True:
            while self._queue:
                if self._queue.popleft() is None:
                    return
            self._wake.wait(self.POLL_S)
            self._wake.clear()

    def _finish(self) -> None:
        f, self._file = self._file, None
        if f is None:
            return
        try:
            try:
                if not self._failed:
                    self._out.writer.finish()
            finally:
                f.close()
        except BaseException as exc:  # noqa: BLE001 - raised on the tick thread by close()
            if not self._failed:  # after a write error, closing fails the same way: reported once
                self._error, self._failed = exc, True


_ROW, _EVENT = 0, 1


def write_mcap(path: Path, rows: Iterable[TelemetryRow], events: Iterable[dict[str, Any]],
               mission: str = "") -> int:
    """An MCAP file of recorded rows and events, merged in time order; claimed atomically. Messages written.

    The channels name the run and its segments as the events do (the first ``run_id`` among them).
    """
    tmp = path.with_name(path.name + ".tmp")
    state = StateTracker()
    try:
        with open(tmp, "wb") as f:
            pending = list(events)
            out = _Channels(f, mission, _run_of(pending))
            i = 0
            for row in rows:
                while i < len(pending) and _t(pending[i]) <= row.t_s:
                    _add_event(out, state, pending[i])
                    i += 1
                out.add_row(time_ns(row.t_s), row_json(row))  # the live file's encoding, byte for byte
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


def _run_of(events: list[dict[str, Any]]) -> dict[str, str]:
    """``run_id`` and ``segments`` ("0,1": every segment in the events) for a rebuilt file's channels."""
    run_id = next((str(e["run_id"]) for e in events if e.get("run_id")), "")
    segments = sorted({e["segment"] for e in events if isinstance(e.get("segment"), int)})
    return {"run_id": run_id, "segments": ",".join(str(s) for s in segments)}


def _t(e: dict[str, Any]) -> float:
    t = e.get("t_s")
    return float(t) if isinstance(t, int | float) and not isinstance(t, bool) else float("-inf")


def _add_event(out: _Channels, state: StateTracker, e: dict[str, Any]) -> None:
    t_ns = time_ns(e.get("t_s"))
    out.add(EVENTS_TOPIC, t_ns, e)
    s = state.event(e)
    if s is not None:
        out.add(STATE_TOPIC, t_ns, s)
