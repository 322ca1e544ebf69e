"""The recorder: one telemetry row per tick, events as JSON lines, written as the run goes.

Flush policy: the CSV is flushed every ``flush_every`` rows (20 ticks = 1 s at
50 ms), and both files at the end of every tick that had events (its row
comes right after them), so a crash loses at most the last second of rows
and no event of a finished tick. A state change's several events (step
ended, transition, step entered, phase entered, attempt started) are one
flush, not one each. Events a reader or an atomic claim depends on at once
(:data:`FLUSH_AT_ONCE`: a checkpoint's line follows its ``checkpoint.json``,
the end of a run) are flushed as they come. Rows wait as lines in a list
until then and go to the file in one ``write`` (20 text-layer writes cost
more than one).
Floats have fixed formats and no wall-clock value goes into
``telemetry.csv``, so the same mission and seed give a byte-identical file
but for its ``run_id`` column. Every row ends with the run's ``run_id`` and
this segment's number (the events' own: issue 29 item 2), put into the
segment's line format once (:func:`~airo_mission.telemetry.rows.row_format`),
so a row costs one ``%`` as before.
Without a run directory everything stays in memory (campaigns).
"""

from __future__ import annotations

import json
import math
import os
import uuid
from pathlib import Path
from typing import IO, Any

from airo_mission.telemetry.rows import COLUMNS, ROW_FORMAT, TelemetryRow, row_format
from airo_mission.telemetry.run_dir import EVENTS_FILE, MISSION_FILE, SUMMARY_FILE, TELEMETRY_FILE

__all__ = ["Recorder", "COLUMNS", "ROW_FORMAT", "json_safe", "FLUSH_AT_ONCE"]

#: events flushed the moment they are recorded (every other one with its tick's row)
FLUSH_AT_ONCE = frozenset({"run_started", "resumed", "checkpoint", "fault", "interrupted", "run_ended"})


def json_safe(value: Any) -> Any:
    """Floats rounded to 9 digits, NaN/inf as None, enums as names: stable JSON."""
    if isinstance(value, float):
        return round(value, 9) if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if hasattr(value, "name") and hasattr(value, "value") and not isinstance(value, str | int):
        return value.name
    return value


def _trim_partial_line(path: Path) -> int:
    """Cut a partial last line (a crash mid-write) so appended lines start clean; the size left."""
    if not path.is_file():
        return 0
    with open(path, "r+b") as f:
        data = f.read()
        end = data.rfind(b"\n") + 1
        if end != len(data):
            f.truncate(end)
    return end


class Recorder:
    """Writes (or keeps) telemetry rows, events and the summary of one run.

    ``append=True`` (a resumed run) appends to the run directory's existing
    files: no second CSV header, a partial last line left by a crash trimmed.
    ``run_id`` and ``segment`` end every row (the session's, as in its events;
    a recorder without a run id makes up a fresh one: a record always names its run).
    """

    def __init__(self, run_dir: Path | None, *, flush_every: int = 20, append: bool = False,
                 durable: bool = True, run_id: str | None = None, segment: int = 0) -> None:
        self.run_dir = run_dir
        self.run_id = run_id or uuid.uuid4().hex
        self.segment = segment
        #: this segment's line format: the values' and the constant ``,run_id,segment`` (one ``%`` a row)
        self._row_format = row_format(self.run_id, segment)
        self.flush_every = flush_every
        #: fsync the summary (a real-time run); a simulated one is atomic by its rename alone
        self.durable = durable
        self.events: list[dict[str, Any]] = []
        self.lines: list[str] = []
        self.rows = 0
        #: formatted rows not yet handed to the file (written at the flush they would have waited for anyway)
        self._pending: list[str] = []
        self._csv: IO[str] | None = None
        self._events: IO[str] | None = None
        #: event lines written but not yet flushed (flushed with the tick's row)
        self._events_waiting = False
        header = ",".join(COLUMNS) + "\n"
        if run_dir is not None:
            mode = "a" if append else "w"
            fresh = True
            if append:
                fresh = _trim_partial_line(run_dir / TELEMETRY_FILE) == 0
                _trim_partial_line(run_dir / EVENTS_FILE)
            self._csv = open(run_dir / TELEMETRY_FILE, mode, encoding="utf-8", newline="")
            self._events = open(run_dir / EVENTS_FILE, mode, encoding="utf-8", newline="")
            if fresh:
                self._csv.write(header)
            self._csv.flush()
        else:
            self.lines.append(header)

    def write_mission(self, data: str | bytes) -> None:
        """``mission.yaml``: the file's own bytes (or a mission given as text), by a temporary file and a
        rename, so a resume never finds half a copy (its hash would refuse the run)."""
        if self.run_dir is None:
            return
        raw = data.encode("utf-8") if isinstance(data, str) else data
        path = self.run_dir / MISSION_FILE
        tmp = path.with_name(f".{MISSION_FILE}.tmp")
        tmp.write_bytes(raw)
        os.replace(tmp, path)

    def row(self, row: TelemetryRow) -> None:
        """One tick (an observer of the run: rows arrive in tick order)."""
        pending = self.lines if self._csv is None else self._pending
        pending.append(self._row_format % row)
        self.rows += 1
        if self._events_waiting:
            self._flush_both()  # the tick's events, with the rows up to its own
        elif len(pending) >= self.flush_every and self._csv is not None:
            self._write_rows()
            self._csv.flush()

    def _write_rows(self) -> None:
        """Hand the waiting rows to the CSV file, in order, in one write."""
        if self._pending and self._csv is not None:
            self._csv.write("".join(self._pending))
            self._pending.clear()

    def event(self, record: dict[str, Any]) -> None:
        """One event (an observer of the run), stored and written JSON-safe (NaN/inf as null)."""
        safe = json_safe(record)
        self.events.append(safe)
        if self._events is not None and self._csv is not None:
            self._events.write(json.dumps(safe, sort_keys=True, allow_nan=False) + "\n")
            self._events_waiting = True
            if safe.get("event") in FLUSH_AT_ONCE:
                self._flush_both()

    def _flush_both(self) -> None:
        """The event lines, then the rows so far, to the OS (the order a crash leaves them in)."""
        self._events_waiting = False
        if self._events is not None and self._csv is not None:
            self._events.flush()
            self._write_rows()
            self._csv.flush()

    def flush(self) -> None:
        self._events_waiting = False
        if self._csv is not None and not self._csv.closed:
            self._write_rows()
        for f in (self._csv, self._events):
            if f is not None and not f.closed:
                f.flush()

    def write_summary(self, summary: dict[str, Any]) -> None:
        if self.run_dir is None:
            return
        path = self.run_dir / SUMMARY_FILE
        tmp = path.with_suffix(".json.tmp")
        try:
            with open(tmp, "w", encoding="utf-8") as f:
                f.write(json.dumps(summary, indent=2, sort_keys=False, allow_nan=False) + "\n")
                f.flush()
                if self.durable:
                    os.fsync(f.fileno())
            tmp.replace(path)
        except OSError:
            tmp.unlink(missing_ok=True)  # never leave a stray .tmp beside the record
            raise

    def close(self) -> None:
        if self._csv is not None and not self._csv.closed:
            self._write_rows()
        for f in (self._csv, self._events):
            if f is not None and not f.closed:
                f.flush()
                f.close()
