"""The one reader of a run directory: events, telemetry, identity, and where an output may go.

Every command that reads a recorded run (``summarize``, ``plot``, ``report``,
``calibrate``, ``compare``, ``export-log``, ``view``, the observations) reads
it here, so they share one policy (docs/records.md):

* **A torn last line is dropped and counted** (a crash mid-write leaves one:
  the recorder writes a line and its newline in one call, so a last line
  without a newline is the only damage a kill can do). **Any other line that
  is not a record is refused**: one ConfigError (exit 2) naming the file and
  the line, never a traceback, never a silently shorter run.
* **Caps sized to memory.** ``telemetry.csv`` is streamed into one
  ``array('d')`` per numeric column (text columns interned): ~1.5 bytes of
  RAM per byte of CSV instead of ~17 for a list of rows; a file over
  :func:`telemetry_cap_bytes` is refused before reading, and so is an
  ``events.jsonl`` over :func:`events_cap_bytes` or a line over its cap.
* **Non-finite values** are refused with file, column and line
  (:meth:`Telemetry.require_finite`; ``t_s``, ``odometry_m`` always), and so
  is a row whose time runs back (:meth:`Telemetry.require_time_order`).
* **A live run is refused** (:func:`open_run`, ``run_lock``): exit 2, nothing written.
* **One run, once.** Every record of a run carries ``run_id`` and
  ``segment`` (0 for the first, +1 per resume): each event, and each row of
  ``telemetry.csv`` (its last two columns); records without them are a
  legacy single run. :func:`run_identity` refuses a file whose records
  name two runs, whose segments go back, or whose time runs back across a
  segment, and gives a key that identifies the run (``run_id``, else the
  first ``run_started`` line) so that ``calibrate RUN RUN`` or a copy of a
  run counts it once. :func:`read_telemetry` refuses rows of two runs or
  segments that go back (at their line), and rows that are not the events'
  run or segments (:func:`~airo_mission.telemetry.segments.check_rows`).
* **Outputs never land on the run's own files** (:func:`output_path`) unless asked by a flag.
* **The previous format** (no ``run_id``, a telemetry header that is a
  prefix of today's: without ``run_id,segment``, whose segments begin at the
  ``resumed`` events' rows) is read; a newer events format or another
  telemetry header is refused saying which.
"""

from __future__ import annotations

import itertools
import json
import math
import operator
import os
import sys
from array import array
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from airo_mission.engine.events import EVENTS_FORMAT
from airo_mission.errors import ConfigError
from airo_mission.printable import printable
from airo_mission.telemetry.rows import COLUMNS, ROW_FIELDS, is_run_id
from airo_mission.telemetry.run_dir import EVENTS_FILE, MISSION_FILE, SUMMARY_FILE, TELEMETRY_FILE
from airo_mission.telemetry.segments import (
    RunIdentity,
    check_rows,
    driven_distance_m,
    run_identity,
    segment_starts,
)

__all__ = [
    "EventLog", "Telemetry", "RunIdentity", "read_events", "read_run_events", "read_telemetry", "open_run",
    "run_identity", "output_path", "telemetry_cap_bytes", "events_cap_bytes", "driven_distance_m", "segment_starts",
    "RUN_FILES", "TEXT_COLUMNS", "MAX_EVENT_LINE", "EVENTS_FORMAT",
]

#: An event is a few hundred bytes; a line this long is not one.
MAX_EVENT_LINE = 1 << 20
#: A telemetry row is ~115 bytes; a line this long is not one.
MAX_TELEMETRY_LINE = 1 << 12
#: The text columns of telemetry.csv (every other column is a number).
TEXT_COLUMNS = frozenset({"state", "mode"})
#: Bytes of RAM per byte of CSV the streaming reader needs (measured: docs/records.md).
RAM_PER_CSV_BYTE = 2.0
#: Bytes of RAM per byte of events.jsonl (a parsed event is a dict of ~1 kB for a ~200-byte line).
RAM_PER_EVENT_BYTE = 8.0
_HARD_CAP_BYTES = 2 << 30
#: The recorded files of a run (what an output may never replace without the explicit flag).
RUN_FILES = frozenset({
    MISSION_FILE, TELEMETRY_FILE, EVENTS_FILE, SUMMARY_FILE, "checkpoint.json", "pipe.yaml", "job.json",
    "summary.previous.json", "frames.blf", "run.mcap", "can_link.json",
})


def _available_bytes() -> int:
    """The memory the kernel says is available (MemAvailable), or the hard cap where it cannot say."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return _HARD_CAP_BYTES * 4


def telemetry_cap_bytes() -> int:
    """The largest telemetry.csv read: a quarter of the available memory at RAM_PER_CSV_BYTE, at most 2 GiB."""
    return int(min(_HARD_CAP_BYTES, _available_bytes() / 4 / RAM_PER_CSV_BYTE))


def events_cap_bytes() -> int:
    """The largest events.jsonl read (same rule at RAM_PER_EVENT_BYTE)."""
    return int(min(_HARD_CAP_BYTES, _available_bytes() / 4 / RAM_PER_EVENT_BYTE))


def _where(path: Path, line: int | None = None) -> str:
    return f"{printable(path)}:{line}" if line is not None else printable(path)


def _check_size(path: Path, cap: int) -> None:
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise ConfigError(f"cannot read {_where(path)}: {exc.strerror or exc}") from None
    if size > cap:
        raise ConfigError(f"{_where(path)}: {size >> 20} MiB is over the {cap >> 20} MiB this machine can read "
                          "(a quarter of its available memory)")


def _lines(path: Path, max_line: int) -> Iterable[tuple[int, str, bool]]:
    """(line number, text, complete) of a file read line by line, each at most ``max_line`` bytes."""
    try:
        f = open(path, "rb")  # noqa: SIM115 - closed in the finally below
    except OSError as exc:
        raise ConfigError(f"cannot read {_where(path)}: {exc.strerror or exc}") from None
    try:
        if not os.path.isfile(path):
            raise ConfigError(f"{_where(path)}: not a regular file")
        n = 0
        while True:
            try:
                raw = f.readline(max_line + 1)
            except OSError as exc:
                raise ConfigError(f"cannot read {_where(path)}: {exc.strerror or exc}") from None
            if not raw:
                return
            n += 1
            complete = raw.endswith(b"\n")
            if len(raw) > max_line:
                raise ConfigError(f"{_where(path, n)}: a line of over {max_line} bytes is not a record")
            try:
                text = raw.decode("utf-8")
            except UnicodeDecodeError:
                if not complete:
                    yield n, "", False  # a torn last line may end inside a character
                    return
                raise ConfigError(f"{_where(path, n)}: bytes that are not UTF-8") from None
            yield n, text, complete
    finally:
        f.close()


# ----------------------------------------------------------------------------- events


@dataclass
class EventLog:
    """The records of ``events.jsonl`` and the torn last line dropped (0 or 1)."""

    path: Path
    events: list[dict[str, Any]]
    dropped_lines: int = 0
    #: 1-based line number of each event (for messages)
    lines: list[int] = field(default_factory=list)


def _event(text: str, path: Path, n: int) -> dict[str, Any]:
    try:
        record = json.loads(text)
    except RecursionError:
        raise ConfigError(f"{_where(path, n)}: not an event (nested too deeply)") from None
    except ValueError as exc:
        raise ConfigError(f"{_where(path, n)}: not an event ({str(exc)[:80]})") from None
    if not isinstance(record, dict) or not isinstance(record.get("event"), str):
        raise ConfigError(f"{_where(path, n)}: not an event (no \"event\" name)")
    return record


def read_events(run_dir: Path, *, required: bool = False) -> EventLog:
    """The events of ``run_dir/events.jsonl`` under the one policy (module docstring).

    A missing file is an empty log, or a ConfigError when ``required``.
    """
    path = Path(run_dir) / EVENTS_FILE
    if not path.exists() and required:
        raise ConfigError(f"{_where(Path(run_dir))}: not a run directory (no {EVENTS_FILE})")
    if not path.exists():
        return EventLog(path, [])
    _check_size(path, events_cap_bytes())
    log = EventLog(path, [])
    for n, text, complete in _lines(path, MAX_EVENT_LINE):
        if not complete:  # a torn last line (text "" when it ended inside a character)
            log.dropped_lines += 1 if text.strip() or not text else 0
        if not complete or not text.strip():
            continue
        log.events.append(_event(text, path, n))
        log.lines.append(n)
    _check_format(log)
    return log


def _check_format(log: EventLog) -> None:
    for e, n in zip(log.events, log.lines, strict=True):
        if e["event"] == "run_started":
            version = e.get("events_format", 1)
            if not isinstance(version, int) or isinstance(version, bool) or version > EVENTS_FORMAT:
                raise ConfigError(f"{_where(log.path, n)}: events format {version!r} was written by a newer "
                                  f"airo-mission (this one reads formats 1 to {EVENTS_FORMAT}); update to read it")


def read_run_events(run_dir: Path, *, required: bool = False) -> tuple[EventLog, RunIdentity]:
    """:func:`read_events` and :func:`run_identity` together: what every fold of a run reads."""
    log = read_events(run_dir, required=required)
    return log, run_identity(log)


# ----------------------------------------------------------------------------- telemetry


@dataclass
class Telemetry:
    """The columns of ``telemetry.csv``: ``array('d')`` for numbers, lists of interned text for state and mode."""

    path: Path
    header: tuple[str, ...]
    columns: dict[str, Any]
    dropped_lines: int = 0
    #: the rows' one ``run_id`` (None: a file of the previous format, or no rows); the column itself is not kept
    run_id: str | None = None

    def __len__(self) -> int:
        return len(self.columns[self.header[0]]) if self.header else 0

    def require_finite(self, names: Sequence[str]) -> None:
        """ConfigError naming the file, the column and the line of the first NaN or infinity in ``names``."""
        for name in names:
            values = self.columns.get(name)
            if values is None:
                raise ConfigError(f"{_where(self.path)}: no {name} column")
            for i, v in enumerate(values):
                if not math.isfinite(v):
                    raise ConfigError(f"{_where(self.path, i + 2)}: column {name} is {v!r}, not a finite number")

    def require_time_order(self) -> None:
        """ConfigError at the first row whose ``t_s`` is earlier than the row before it (docs/records.md).

        Every segment of a run goes on from the time the one before it
        stopped; rows whose time runs back are two runs' rows, or segments
        out of order, and every fold over time (np.interp, the plot) would
        mix them.
        """
        t = self.columns.get("t_s")
        if t is None:
            return
        prev = -math.inf
        for i, v in enumerate(t):
            if v < prev:
                raise ConfigError(f"{_where(self.path, i + 2)}: t_s runs back from {prev:.3f} to {v:.3f} s "
                                  "(rows of two runs, or segments out of order)")
            prev = v


def _header(text: str, path: Path) -> tuple[str, ...]:
    header = tuple(text.rstrip("\r\n").split(","))
    if header == COLUMNS or (COLUMNS.index("odometry_m") < len(header) <= len(ROW_FIELDS)
                             and header == COLUMNS[: len(header)]):
        return header  # today's, or an earlier version's (fewer columns at the end, no run columns)
    missing = [c for c in COLUMNS if c not in header]
    raise ConfigError(f"{_where(path, 1)}: header is not the telemetry columns of this version "
                      f"(missing columns: {', '.join(missing)[:80] or 'none, but in another order'}); "
                      "written by another airo-mission, or not a telemetry file")


def _open_telemetry(run_dir: Path) -> tuple[Path, Iterator[tuple[int, str, bool]], tuple[str, ...]]:
    """``telemetry.csv`` located, size-capped and its header parsed; the rows left unread.

    Split out of :func:`read_telemetry` (issue 24, McCabe <= 15): the refusals
    that come before any row, in the same order, with the same messages.
    """
    path = Path(run_dir) / TELEMETRY_FILE
    if not path.is_file():
        raise ConfigError(f"{_where(Path(run_dir))}: not a run directory (no {TELEMETRY_FILE})")
    _check_size(path, telemetry_cap_bytes())
    lines = iter(_lines(path, MAX_TELEMETRY_LINE))
    first = next(lines, None)
    if first is None or not first[2]:
        raise ConfigError(f"{_where(path)}: empty telemetry file (no header)")
    return path, lines, _header(first[1], path)


def _one_run(path: Path, lines: Iterable[tuple[int, str, bool]], index: int, ids: set[str]) -> str | None:
    """The rows' one ``run_id`` (None: no rows); ConfigError at the first row of another run, or not a run id.

    The row loop only collects the ids into a set (a builtin ``add``: a run
    column costs the reader no Python call per row); only when the set holds
    two is the file read again, to name the line.
    """
    if len(ids) == 1:
        (run_id,) = ids
        if is_run_id(run_id):
            return run_id
        raise ConfigError(f"{_where(path, 2)}: run_id {printable(run_id)!r} is not a run id")
    first: str | None = None
    for n, text, complete in lines:
        parts = text.rstrip("\r\n").split(",")
        if n == 1 or not complete or len(parts) <= index:
            continue
        value = parts[index]
        if first is None:
            first = value
            if not is_run_id(value):
                raise ConfigError(f"{_where(path, n)}: run_id {printable(value)!r} is not a run id")
        elif value != first:
            raise ConfigError(f"{_where(path, n)}: a row of run {printable(value)} in the rows of run "
                              f"{printable(first)}: two runs' telemetry in one file; keep each run in its own directory")
    return first


def _check_segments(path: Path, segments: Sequence[float]) -> None:
    """ConfigError at the first row whose ``segment`` is not a whole number or goes back (a resume appends the next one).

    One pass of builtins in the usual case; the loop that names the line runs only when something is wrong.
    """
    if all(map(operator.le, segments, itertools.islice(segments, 1, None))) and all(
            v >= 0 and v.is_integer() for v in set(segments)):
        return
    last = 0.0
    for i, v in enumerate(segments):
        if v != last and not (v > last and v.is_integer()):
            raise ConfigError(f"{_where(path, i + 2)}: segment {v:g} after segment {last:g}: "
                              "the segments of this run are out of order")
        last = v


def _read_rows(path: Path, lines: Iterator[tuple[int, str, bool]], width: int,
               sinks: list[tuple[int, bool, Callable[[Any], None]]]) -> int:
    """The row loop of :func:`read_telemetry`: each row's fields appended to their sinks; 1 if a torn last line was dropped.

    Split out (issue 24, McCabe <= 15) so the hot loop stays one tight
    function; blank lines are skipped, a short/long or unparsable row refused.
    """
    intern = sys.intern
    for n, text, complete in lines:
        if not complete:
            return 1
        parts = text.rstrip("\r\n").split(",")
        if len(parts) != width:
            if parts == [""]:
                continue
            raise ConfigError(f"{_where(path, n)}: not a telemetry row ({len(parts)} fields, expected {width})")
        try:
            for i, is_text, append in sinks:
                append(intern(parts[i]) if is_text else float(parts[i]))
        except ValueError as exc:
            raise ConfigError(f"{_where(path, n)}: not a telemetry row ({exc})") from None
    return 0


#: the columns every read keeps, whatever it asked for (the checks need them)
_ALWAYS = ("t_s", "odometry_m", "segment")


def read_telemetry(run_dir: Path, columns: Sequence[str] | None = None, *, log: EventLog | None = None) -> Telemetry:
    """``run_dir/telemetry.csv`` streamed into columns (all, or only ``columns``); the one policy.

    ConfigError when the file is missing, over the cap, not today's (or an
    earlier) header, or has a line that is not a row; ``t_s`` and
    ``odometry_m`` must be finite; the rows must be one run's, their
    segments in order, and the run and segments of the events (``log``, the
    run's events when the caller has read them; else read here).
    """
    path, lines, header = _open_telemetry(run_dir)
    wanted = [(i, h) for i, h in enumerate(header) if h != "run_id" and (columns is None or h in columns or h in _ALWAYS)]
    cols: dict[str, Any] = {h: ([] if h in TEXT_COLUMNS else array("d")) for _, h in wanted}
    sinks = [(i, h in TEXT_COLUMNS, cols[h].append) for i, h in wanted]
    ids: set[str] = set()
    if "run_id" in header:
        sinks.append((header.index("run_id"), True, ids.add))
    dropped = _read_rows(path, lines, len(header), sinks)
    run_id = _one_run(path, _lines(path, MAX_TELEMETRY_LINE), header.index("run_id"), ids) if ids else None
    telemetry = Telemetry(path, tuple(h for _, h in wanted), cols, dropped, run_id)
    telemetry.require_finite([c for c in ("t_s", "odometry_m") if c in cols])
    _check_run(telemetry, run_dir, log)
    return telemetry


def _check_run(telemetry: Telemetry, run_dir: Path, log: EventLog | None) -> None:
    """The rows' segments in order, their time too, and both the events' (``log``, else read here).

    Split out of :func:`read_telemetry` (McCabe <= 15).
    """
    segments = telemetry.columns.get("segment")
    if segments is not None:
        _check_segments(telemetry.path, segments)
    telemetry.require_time_order()
    if log is None:
        log = read_events(run_dir)
    check_rows(telemetry.path, telemetry.run_id, segments, log, run_identity(log))


# ----------------------------------------------------------------------------- the directory


def open_run(run_dir: Path, *, what: str, allow_live: bool = False) -> Path:
    """The run directory, checked: it exists, and no process is still writing it (unless ``allow_live``).

    ``what`` names the command in the refusal (``report``, ``plot``): exit 2,
    nothing read, nothing written.
    """
    from airo_mission.telemetry.run_lock import ensure_not_live

    path = Path(run_dir)
    if not path.is_dir():
        raise ConfigError(f"{what} {_where(path)}: not a run directory")
    if not allow_live:
        ensure_not_live(path, what=what)
    return path


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def is_run_file(path: Path, run_dir: Path) -> bool:
    """``path`` is (or is a link to) one of the recorded files of ``run_dir`` (RUN_FILES, a resume's ``.partN``)."""
    run_dir = Path(run_dir)
    try:
        names = [p.name for p in run_dir.iterdir()]
    except OSError:
        names = []
    recorded = [run_dir / n for n in names if n in RUN_FILES or ".part" in n]
    target = Path(os.path.abspath(path))
    for f in recorded:
        if Path(os.path.abspath(f)) == target or _same_file(target, f):
            return True
    return target.parent == Path(os.path.abspath(run_dir)) and target.name in RUN_FILES


def output_path(out: Path, run_dir: Path, *, option: str = "-o", overwrite_run_file: bool = False,
                flag: str = "--overwrite-run-file") -> Path:
    """``out``, unless it would replace a recorded file of ``run_dir`` (refused, unless ``overwrite_run_file``)."""
    out = Path(out)
    if not overwrite_run_file and is_run_file(out, run_dir):
        raise ConfigError(f"{option} {printable(out)}: that is a file of the run being read ({printable(run_dir)}); "
                          f"choose another file (or pass {flag} to replace it)")
    return out
