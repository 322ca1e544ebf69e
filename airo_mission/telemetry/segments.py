"""A run's identity and its segments: one run per record, in order, counted once; distance as driven.

Every record of a run carries ``run_id`` and ``segment`` (0 for the first,
+1 per resume; events format 2, and the last two columns of
``telemetry.csv``); a record without them is a legacy single run, whose
segments begin at each ``resumed`` event (in ``telemetry.csv``: at the row
that event's ``rows`` names). Used by the one run reader
(:mod:`airo_mission.telemetry.record`) and by whoever sums a run's travel
(the report's "distance driven").
"""

from __future__ import annotations

import bisect
import hashlib
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from airo_mission.errors import ConfigError
from airo_mission.printable import printable

__all__ = ["RunIdentity", "run_identity", "Boundary", "segment_boundaries", "segment_starts", "driven_distance_m",
           "check_same_run", "check_rows", "column_starts"]


class EventLog(Protocol):
    """What is checked: the records, their line numbers, the file (``telemetry.record.EventLog``)."""

    path: Path
    events: list[dict[str, Any]]
    lines: list[int]


def _where(log: EventLog, line: int) -> str:
    return f"{printable(log.path)}:{line}"


@dataclass(frozen=True)
class RunIdentity:
    """Who a run is: its ``run_id`` (None: a legacy file), its segments, and a key that is the same for copies."""

    run_id: str | None
    segments: int
    key: str


def _same_run_id(log: EventLog, n: int, rid: Any, run_id: str | None) -> str | None:
    """The run's id after this event's ``rid``: the first one seen, every later one the same. ConfigError otherwise.

    Split out of :func:`run_identity` (issue 24, McCabe <= 15); same checks, same messages.
    """
    if rid is None:
        return run_id
    if not isinstance(rid, str):
        raise ConfigError(f"{_where(log, n)}: run_id {rid!r} is not a string")
    if run_id is None:
        return rid
    if rid != run_id:
        raise ConfigError(f"{_where(log, n)}: a record of run {printable(rid)} in run {printable(run_id)}: "
                          "two runs' events in one file; keep each run in its own directory")
    return run_id


def _segment_after(log: EventLog, n: int, e: dict[str, Any], seg: Any, segment: int, segment_end_t: float,
                   last_t: float) -> tuple[int, float]:
    """(segment, time the previous segment ended) after event ``e``, whose ``segment`` field is ``seg``.

    Split out of :func:`run_identity` (issue 24, McCabe <= 15): a segment
    never goes back; a new one starts at its ``segment`` field or, in a legacy
    file without one, at a ``resumed`` event.
    """
    if seg is not None:
        if not isinstance(seg, int) or isinstance(seg, bool) or seg < segment:
            raise ConfigError(f"{_where(log, n)}: segment {seg!r} after segment {segment}: "
                              "the segments of this run are out of order")
        if seg > segment:
            return seg, last_t
    elif e["event"] == "resumed":  # a legacy file: the resume is the segment boundary
        return segment + 1, last_t
    return segment, segment_end_t


def _last_t_after(log: EventLog, n: int, t: Any, segment: int, segment_end_t: float, last_t: float) -> float:
    """The latest time seen after an event at ``t`` (ignored unless a finite number); time never runs back across a segment.

    Split out of :func:`run_identity` (issue 24, McCabe <= 15); same check, same message.
    """
    if isinstance(t, int | float) and not isinstance(t, bool) and math.isfinite(t):
        if t < segment_end_t - 1e-9:
            raise ConfigError(f"{_where(log, n)}: time runs back to {t:.3f} s in segment {segment} "
                              f"(the previous segment ended at {segment_end_t:.3f} s)")
        return max(last_t, t)
    return last_t


def run_identity(log: EventLog) -> RunIdentity:
    """Check that ``log`` is one run in order (module docstring); its identity. ConfigError otherwise."""
    run_id: str | None = None
    segment, last_t, segment_end_t = 0, -math.inf, -math.inf
    first_started = ""
    for e, n in zip(log.events, log.lines, strict=True):
        rid, seg = e.get("run_id"), e.get("segment")
        if e["event"] == "run_started":
            if first_started:  # a resume goes on with "resumed"; a second start is another run
                raise ConfigError(f"{_where(log, n)}: a second run_started: two runs' events in one file; "
                                  "keep each run in its own directory")
            first_started = json.dumps(e, sort_keys=True)
        run_id = _same_run_id(log, n, rid, run_id)
        segment, segment_end_t = _segment_after(log, n, e, seg, segment, segment_end_t, last_t)
        last_t = _last_t_after(log, n, e.get("t_s"), segment, segment_end_t, last_t)
    key = run_id or ("sha256:" + hashlib.sha256(first_started.encode()).hexdigest() if first_started else "")
    return RunIdentity(run_id, segment + 1, key)


def check_same_run(doc: Any, run_id: str | None, path: Path) -> None:
    """ConfigError when ``doc`` (summary.json, checkpoint.json) names another run than the events' ``run_id``.

    A summary copied in from another run (or left by an earlier run in the
    same directory) would put that run's result beside these events.
    """
    rid = doc.get("run_id") if isinstance(doc, dict) else None
    if isinstance(rid, str) and rid and run_id is not None and rid != run_id:
        raise ConfigError(f"{printable(path)}: the record of run {printable(rid)}, beside the events of run "
                          f"{printable(run_id)}: not this run's; rebuild it with "
                          f"`airo-mission summarize {printable(path.parent)}`")


def _resumes(log: EventLog) -> dict[int, tuple[int | None, int]]:
    """segment -> (its ``resumed`` event's ``rows``, that event's line): where each later segment's rows begin.

    A legacy file (no ``segment`` fields) numbers its segments by the ``resumed`` events.
    """
    out: dict[int, tuple[int | None, int]] = {}
    segment = 0
    for e, n in zip(log.events, log.lines, strict=True):
        raw = e.get("segment")
        if e["event"] == "resumed":
            segment = raw if isinstance(raw, int) and not isinstance(raw, bool) else segment + 1
            rows = e.get("rows")
            out.setdefault(segment, (rows if isinstance(rows, int) and not isinstance(rows, bool) else None, n))
    return out


def column_starts(segments: Sequence[float]) -> list[tuple[int, int]]:
    """(segment, first row) of every segment in a ``segment`` column, in order (the first row's included)."""
    out: list[tuple[int, int]] = []
    prev = None
    for i, v in enumerate(segments):
        if v != prev:
            out.append((int(v), i))
            prev = v
    return out


def check_rows(path: Path, rows_run_id: str | None, segments: Sequence[float] | None, log: EventLog,
               identity: RunIdentity) -> None:
    """ConfigError when telemetry rows (of ``path``) are not the run or the segments of its events (``log``).

    ``rows_run_id``: the rows' one run id (None: the previous format, nothing
    to check); ``segments``: their ``segment`` column. Each segment's rows
    begin where its ``resumed`` event says (its ``rows``: the rows the earlier
    segments left) and no row is of a segment the events do not have. With
    no events there is nothing to check against.
    """
    if rows_run_id is None or not log.events:
        return
    if identity.run_id != rows_run_id:
        events_run = f"run {printable(identity.run_id)}" if identity.run_id else "a run without an id (an older version)"
        raise ConfigError(f"{printable(path)}:2: rows of run {printable(rows_run_id)} beside the events of "
                          f"{events_run} ({printable(log.path)}): not this run's telemetry; "
                          "keep each run in its own directory")
    resumes = _resumes(log)
    for seg, row in column_starts(segments or ()):
        if seg >= identity.segments:
            raise ConfigError(f"{printable(path)}:{row + 2}: rows of segment {seg}, but {printable(log.path)} has "
                              f"segments 0 to {identity.segments - 1}: not this run's telemetry")
        rows, line = resumes.get(seg, (None, 0))
        if rows is not None and rows != row:
            raise ConfigError(f"{printable(path)}:{row + 2}: segment {seg} begins after {row} rows, but its resume "
                              f"({_where(log, line)}) came after {rows}: rows lost or added at the boundary")


@dataclass(frozen=True)
class Boundary:
    """Where a later segment begins: its first row, and the robot's place as the record has it.

    ``stopped_m``: odometry where the earlier segment stopped (its last
    event, ``resumed.stopped_distance_m``), which may be past the last row
    when the telemetry's tail was lost; ``resumed_m``: odometry at the
    resume (the ``resumed`` event's ``distance_m``). Either None when the
    record does not say (format 1).
    """

    row: int
    stopped_m: float | None = None
    resumed_m: float | None = None


def driven_distance_m(odometry_m: Sequence[float], jumps_at: Iterable[int | Boundary] = ()) -> float:
    """Distance driven: the sum of |Δodometry| between rows, a segment's boundary counted as driven, never as a jump.

    At a :class:`Boundary` the step from the earlier segment's last row to
    the later one's first is replaced by what was driven: last row → where
    it stopped (a lost telemetry tail was driven) and where it resumed →
    first row; the move from where it stopped to where it resumed (a
    simulated robot put back to its checkpoint by an earlier version) is
    not driving. A plain index (or a boundary the record says nothing
    about) skips the step.
    """
    marks = {b.row if isinstance(b, Boundary) else b: b for b in jumps_at}
    total = 0.0
    prev: float | None = None
    for i, d in enumerate(odometry_m):
        if prev is not None:
            total += _step_m(prev, d, marks.get(i))
        prev = d
    return total


def _step_m(prev: float, d: float, mark: int | Boundary | None) -> float:
    if mark is None:
        return abs(d - prev)
    if isinstance(mark, Boundary) and mark.stopped_m is not None and mark.resumed_m is not None:
        return abs(mark.stopped_m - prev) + abs(d - mark.resumed_m)
    return 0.0


def segment_boundaries(events: Iterable[dict[str, Any]], t_s: Sequence[float],
                       segments: Sequence[float] | None = None) -> list[Boundary]:
    """The :class:`Boundary` of every segment after the first, at rows of ``t_s`` (ascending).

    ``segments``: the telemetry's ``segment`` column, when it has one: each
    boundary is where its number changes (the row says which segment it is),
    and the ``resumed`` event of that segment says where the robot stopped and
    resumed. Without it (the previous format) a segment starts at a
    ``resumed`` event (whose ``rows`` is the number of rows the earlier
    segments left: the exact index), or at the first record of a higher
    ``segment`` number; without ``rows`` its first row is the first at or
    after that event's time.
    """
    if segments:
        return _column_boundaries(events, segments)
    found: list[Boundary] = []
    segment = 0
    for e in events:
        raw = e.get("segment")
        seg = raw if isinstance(raw, int) and not isinstance(raw, bool) else segment
        begins = e.get("event") == "resumed" or seg > segment
        segment = max(segment, seg)
        if not begins:
            continue
        i = _first_row(e, t_s)
        if i is None or not 0 < i < len(t_s) or (found and found[-1].row == i):
            continue
        resumed = e.get("event") == "resumed"
        found.append(Boundary(i, _finite(e.get("stopped_distance_m")) if resumed else None,
                              _finite(e.get("distance_m")) if resumed else None))
    return found


def _column_boundaries(events: Iterable[dict[str, Any]], segments: Sequence[float]) -> list[Boundary]:
    """:func:`segment_boundaries` from a ``segment`` column: its changes, with the matching ``resumed`` events' places."""
    resumed: dict[int, dict[str, Any]] = {}
    segment = 0
    for e in events:
        if e.get("event") == "resumed":
            raw = e.get("segment")
            segment = raw if isinstance(raw, int) and not isinstance(raw, bool) else segment + 1
            resumed.setdefault(segment, e)
    found = []
    for seg, row in column_starts(segments)[1:]:
        e = resumed.get(seg, {})
        found.append(Boundary(row, _finite(e.get("stopped_distance_m")), _finite(e.get("distance_m"))))
    return found


def segment_starts(events: Iterable[dict[str, Any]], t_s: Sequence[float],
                   segments: Sequence[float] | None = None) -> list[int]:
    """The first row of every segment after the first (:func:`segment_boundaries`' rows)."""
    return [b.row for b in segment_boundaries(events, t_s, segments)]


def _finite(v: Any) -> float | None:
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) else None


def _first_row(e: dict[str, Any], t_s: Sequence[float]) -> int | None:
    rows, t = e.get("rows"), e.get("t_s")
    if e.get("event") == "resumed" and isinstance(rows, int) and not isinstance(rows, bool):
        return rows
    if isinstance(t, int | float) and not isinstance(t, bool) and math.isfinite(t):
        return bisect.bisect_left(t_s, t)
    return None
