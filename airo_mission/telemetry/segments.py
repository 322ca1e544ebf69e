"""A run's identity and its segments: one run per record, in order, counted once; distance as driven.

Every record of a run carries ``run_id`` and ``segment`` (0 for the first,
+1 per resume; events format 2); a record without them is a legacy single
run, whose segments begin at each ``resumed`` event. Used by the one run
reader (:mod:`airo_mission.telemetry.record`) and by whoever sums a run's
travel (the report's "distance driven").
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

__all__ = ["RunIdentity", "run_identity", "segment_starts", "driven_distance_m", "check_same_run"]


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
        if rid is not None:
            if not isinstance(rid, str):
                raise ConfigError(f"{_where(log, n)}: run_id {rid!r} is not a string")
            if run_id is None:
                run_id = rid
            elif rid != run_id:
                raise ConfigError(f"{_where(log, n)}: a record of run {printable(rid)} in run {printable(run_id)}: "
                                  "two runs' events in one file; keep each run in its own directory")
        if seg is not None:
            if not isinstance(seg, int) or isinstance(seg, bool) or seg < segment:
                raise ConfigError(f"{_where(log, n)}: segment {seg!r} after segment {segment}: "
                                  "the segments of this run are out of order")
            if seg > segment:
                segment, segment_end_t = seg, last_t
        elif e["event"] == "resumed":  # a legacy file: the resume is the segment boundary
            segment, segment_end_t = segment + 1, last_t
        t = e.get("t_s")
        if isinstance(t, int | float) and not isinstance(t, bool) and math.isfinite(t):
            if t < segment_end_t - 1e-9:
                raise ConfigError(f"{_where(log, n)}: time runs back to {t:.3f} s in segment {segment} "
                                  f"(the previous segment ended at {segment_end_t:.3f} s)")
            last_t = max(last_t, t)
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


def driven_distance_m(odometry_m: Sequence[float], jumps_at: Iterable[int] = ()) -> float:
    """Distance driven: the sum of |Δodometry| between rows, not counting the step into each index of ``jumps_at``.

    A resume may start a segment where the robot was put back (the
    simulator's checkpoint); that jump is not driving.
    """
    skip = set(jumps_at)
    total = 0.0
    prev: float | None = None
    for i, d in enumerate(odometry_m):
        if prev is not None and i not in skip:
            total += abs(d - prev)
        prev = d
    return total


def segment_starts(events: Iterable[dict[str, Any]], t_s: Sequence[float]) -> list[int]:
    """Indices into the rows (their times ``t_s``, ascending) of the first row of every segment after the first.

    A segment starts at a ``resumed`` event (whose ``rows`` is the number of
    rows the earlier segments left: the exact index), or at the first record
    of a higher ``segment`` number; without ``rows`` its first row is the
    first at or after that event's time.
    """
    starts: list[int] = []
    segment = 0
    for e in events:
        raw = e.get("segment")
        seg = raw if isinstance(raw, int) and not isinstance(raw, bool) else segment
        begins = e.get("event") == "resumed" or seg > segment
        segment = max(segment, seg)
        if not begins:
            continue
        i = _first_row(e, t_s)
        if i is not None and 0 < i < len(t_s) and (not starts or starts[-1] != i):
            starts.append(i)
    return starts


def _first_row(e: dict[str, Any], t_s: Sequence[float]) -> int | None:
    rows, t = e.get("rows"), e.get("t_s")
    if e.get("event") == "resumed" and isinstance(rows, int) and not isinstance(rows, bool):
        return rows
    if isinstance(t, int | float) and not isinstance(t, bool) and math.isfinite(t):
        return bisect.bisect_left(t_s, t)
    return None
