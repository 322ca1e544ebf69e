"""The summary of a run as a fold over its events and telemetry rows: live and after a crash alike.

:class:`SummaryReducer` is an observer of the run (``event``, ``row``); its
:meth:`~SummaryReducer.summary` is the ``summary.json`` document. The runner's
session feeds it live; ``airo-mission summarize`` feeds it what a run
directory still holds, so a completed run's rebuilt summary equals its live
one in every field but the wall-clock ones (``wall_time_s``) and the
live-only counters the session passes in (``overruns``). A run without a
``run_ended`` event (killed) is reported as ``interrupted``, exit 137.

Step records come from ``step_entered`` / ``attempt_started`` / ``detection``
/ ``step_ended``; ``resumed`` replaces them with the checkpoint's records (a
resumed run goes on in the same directory, and the steps after the
checkpoint start again). Step indices outside the mission's steps (as the
``run_started`` event lists them) are ignored, so a damaged file cannot make
the fold allocate without bound.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from airo_mission.exit_codes import ExitCode, for_result, for_stop
from airo_mission.telemetry.recorder import json_safe
from airo_mission.telemetry.rows import ODOMETRY_DIGITS, T_DIGITS
from airo_mission.telemetry.summary import build_summary, step_entry

__all__ = ["SummaryReducer", "StepRecord", "DETECTION_KEYS"]

#: What a step's ``detections`` entry keeps of a ``detection`` event.
DETECTION_KEYS = ("t_s", "distance_m", "delta_psi2_deg", "statistic", "detector", "attempt")


@dataclass
class StepRecord:
    """How one step of the mission went (or that it was not reached)."""

    kind: str
    result: str = "not_reached"
    reason: str = ""
    attempts: int = 0
    started_s: float | None = None
    ended_s: float | None = None
    detections: list[dict[str, Any]] = field(default_factory=list)


def _num(value: Any) -> float | None:
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else None


class SummaryReducer:
    """Folds events and rows into the summary (see the module docstring)."""

    def __init__(self) -> None:
        self.mission = ""
        self.seed: int | None = None
        self.backend: str | None = None
        self.mission_sha256: str | None = None
        self.started_utc: str | None = None
        self.ended_utc: str | None = None
        self.software_version: str | None = None
        self.job: dict[str, Any] | None = None
        self.robot: dict[str, Any] | None = None
        self.steps: list[StepRecord] = []
        self.resumes: list[dict[str, Any]] = []
        self.t0_s: float | None = None
        self.entry_odometry_m = 0.0
        self.final_state = "idle"
        self.result: str | None = None
        self.reason = ""
        self.exit_code: int | None = None
        self.ticks: int | None = None
        self.rows = 0
        self._last_row: Any = None
        self.last_event_t_s: float | None = None
        self.last_event_distance_m: float | None = None
        self.events = 0
        #: the run's id and the newest segment its records carry (engine/entry.py ``Entry.stamp``)
        self.run_id: str | None = None
        #: the run's resolved inputs as its run_started recorded them (engine/identity.py)
        self.inputs: dict[str, Any] | None = None
        self.segment: int | None = None

    # ------------------------------------------------------------- observer
    def row(self, row: Any) -> None:
        """A telemetry row (anything with ``t_s`` and ``odometry_m``); only the newest is kept, per tick."""
        self.rows += 1
        self._last_row = row

    def newest_row(self, row: Any) -> None:
        """The newest row, handed over at summary time (the live path does not feed every row)."""
        self._last_row = row

    @property
    def last_row_t_s(self) -> float | None:
        """The newest row's time, rounded as the CSV records it."""
        return None if self._last_row is None else round(self._last_row.t_s, T_DIGITS)

    @property
    def last_row_distance_m(self) -> float | None:
        return None if self._last_row is None else round(self._last_row.odometry_m, ODOMETRY_DIGITS)

    def event(self, e: dict[str, Any]) -> None:
        self.events += 1
        name = e.get("event")
        t = _num(e.get("t_s"))
        if t is not None:
            self.last_event_t_s = t
        d = _num(e.get("distance_m"))
        if d is not None:
            self.last_event_distance_m = d
        if isinstance(e.get("run_id"), str):
            self.run_id = e["run_id"]
            segment = e.get("segment")
            self.segment = segment if isinstance(segment, int) and not isinstance(segment, bool) else self.segment
        handler = _HANDLERS.get(name) if isinstance(name, str) else None
        if handler is not None:
            handler(self, e, t)

    # ------------------------------------------------------------- the fold
    def _step(self, e: dict[str, Any]) -> StepRecord | None:
        i = e.get("step")
        if isinstance(i, int) and not isinstance(i, bool) and 0 <= i < len(self.steps):
            return self.steps[i]
        return None

    def _run_started(self, e: dict[str, Any], t: float | None) -> None:
        self.mission = str(e.get("mission", ""))
        self.seed = e.get("seed") if isinstance(e.get("seed"), int) else None
        self.backend = e.get("backend") if isinstance(e.get("backend"), str) else None
        self.mission_sha256 = e.get("mission_sha256") if isinstance(e.get("mission_sha256"), str) else None
        self.started_utc = e.get("started_utc") if isinstance(e.get("started_utc"), str) else None
        self.software_version = e.get("software_version") if isinstance(e.get("software_version"), str) else None
        self.job = e.get("job") if isinstance(e.get("job"), dict) else None
        self.inputs = e.get("inputs") if isinstance(e.get("inputs"), dict) else None
        self.robot = e.get("robot") if isinstance(e.get("robot"), dict) else None
        kinds = e.get("steps")
        self.steps = [StepRecord(str(k)) for k in kinds] if isinstance(kinds, list) else []
        self.final_state = str(e.get("state", "idle"))

    def _mission_started(self, e: dict[str, Any], t: float | None) -> None:
        self.t0_s = t
        self.entry_odometry_m = _num(e.get("entry_odometry_m")) or 0.0

    def _resumed(self, e: dict[str, Any], t: float | None) -> None:
        # the earlier ending no longer holds; the checkpoint's records replace what came after it
        self.result, self.reason, self.exit_code, self.ticks = None, "", None, None
        self.ended_utc = None
        k = self._clear_after_checkpoint(e)
        if k is not None:
            self._restart_step(k, e)
        self.t0_s = _num(e.get("t0_s"))
        self.entry_odometry_m = _num(e.get("entry_odometry_m")) or 0.0
        if isinstance(e.get("seed"), int):
            self.seed = e["seed"]
        record = {k: e[k] for k in _RESUME_KEYS if k in e}
        self.resumes.append(record)

    def _clear_after_checkpoint(self, e: dict[str, Any]) -> int | None:
        """The steps after the checkpoint's step reset; that step's index when it starts again, else None.

        Split out of :meth:`_resumed` (issue 24, McCabe <= 15). None also when
        ``step`` is not a step of this mission, or when the step goes on where
        it stopped (``continues``, engine/resume.py): its record stays.
        """
        k = e.get("step")
        if not (isinstance(k, int) and not isinstance(k, bool) and 0 <= k < len(self.steps)):
            return None
        for i in range(k + 1, len(self.steps)):  # steps after the checkpoint's start again
            self.steps[i] = StepRecord(self.steps[i].kind)
        rec = self.steps[k]
        if e.get("continues") is True:  # the step goes on where it stopped (engine/resume.py): its record stays
            self.steps[k] = StepRecord(rec.kind, started_s=rec.started_s, detections=list(rec.detections))
            return None
        return k

    def _restart_step(self, k: int, e: dict[str, Any]) -> None:
        """Step ``k`` starts again: a retry keeps its start and the detections of its earlier attempts.

        Split out of :meth:`_resumed` (issue 24, McCabe <= 15).
        """
        attempt = e.get("attempt")
        rec = self.steps[k]
        kept = rec.detections if e.get("reason") == "retry" and isinstance(attempt, int) else []
        fresh = StepRecord(rec.kind, started_s=rec.started_s if kept or e.get("reason") == "retry" else None)
        fresh.detections = [d for d in kept if isinstance(d.get("attempt"), int) and d["attempt"] < attempt]
        self.steps[k] = fresh

    def _step_entered(self, e: dict[str, Any], t: float | None) -> None:
        rec = self._step(e)
        if rec is None:
            return
        rec.result = "running"
        rec.started_s = _num(e.get("started_s"))
        rec.ended_s = None
        attempt = e.get("attempt")
        rec.attempts = attempt if isinstance(attempt, int) else max(rec.attempts, 1)

    def _attempt_started(self, e: dict[str, Any], t: float | None) -> None:
        rec = self._step(e)
        if rec is not None and isinstance(e.get("attempt"), int):
            rec.attempts = e["attempt"]

    def _detection(self, e: dict[str, Any], t: float | None) -> None:
        rec = self._step(e)
        if rec is not None:
            rec.detections.append({k: e[k] for k in DETECTION_KEYS if k in e})

    def _step_ended(self, e: dict[str, Any], t: float | None) -> None:
        rec = self._step(e)
        if rec is None:
            return
        rec.result, rec.reason, rec.ended_s = str(e.get("result", "")), str(e.get("reason", "")), t
        if isinstance(e.get("attempts"), int):
            rec.attempts = e["attempts"]

    def _transition(self, e: dict[str, Any], t: float | None) -> None:
        self.final_state = str(e.get("to", self.final_state))

    def _stopped(self, e: dict[str, Any], t: float | None) -> None:
        kind = str(e.get("kind", ""))
        self.result = "faulted" if e.get("event") == "fault" else "interrupted"
        self.reason = f"{kind}: {e.get('reason', '')}"
        self.exit_code = int(ExitCode.FAULT) if self.result == "faulted" else int(for_stop(kind))

    def _run_ended(self, e: dict[str, Any], t: float | None) -> None:
        self.result = str(e.get("result", "faulted"))
        self.reason = str(e.get("reason", ""))
        code = e.get("exit_code")
        self.exit_code = code if isinstance(code, int) else int(for_result(self.result))
        self.final_state = str(e.get("final_state", self.final_state))
        self.ticks = e.get("ticks") if isinstance(e.get("ticks"), int) else None
        self.ended_utc = e.get("ended_utc") if isinstance(e.get("ended_utc"), str) else None

    # ------------------------------------------------------------- the document
    def _step_entries(self, now: float, *, killed: bool) -> list[dict[str, Any]]:
        """The steps as the summary lists them; a killed run's running step ends ``interrupted`` at ``now``."""
        entries = []
        for i, rec in enumerate(self.steps):
            result, reason, ended = rec.result, rec.reason, rec.ended_s
            if killed and result == "running":
                result, reason, ended = "interrupted", "run ended here", now
            end = ended if ended is not None else (now if rec.started_s is not None else None)
            entries.append(step_entry(i, rec.kind, result, reason, rec.attempts, rec.started_s, end,
                                      list(rec.detections)))
        return entries

    @property
    def ended(self) -> bool:
        return self.result is not None and self.exit_code is not None

    def now_s(self) -> float:
        """The latest time the fold knows of (last row, or a later event)."""
        times = [x for x in (self.last_row_t_s, self.last_event_t_s) if x is not None]
        return max(times) if times else 0.0

    def summary(self, *, extra: dict[str, Any] | None = None, ticks: int | None = None) -> dict[str, Any]:
        """The summary.json document as far as the fold goes (a killed run: ``interrupted``, 137).

        ``ticks`` (live) overrides the row count when the fold has no
        ``run_ended`` yet; ``extra`` adds live-only fields (``wall_time_s``,
        ``overruns``).
        """
        now = self.now_s()
        result, reason, exit_code = self.result, self.reason, self.exit_code
        killed = result is None
        if killed:
            result, exit_code = "interrupted", int(ExitCode.KILLED)
            reason = f"run ended without a final state (process killed?); rebuilt from {self.rows} telemetry rows"
        assert result is not None
        entries = self._step_entries(now, killed=killed)
        distance = self.last_row_distance_m if self.last_row_distance_m is not None else self.last_event_distance_m
        t0 = self.t0_s if self.t0_s is not None else now
        n_ticks = self.ticks if self.ticks is not None else (ticks if ticks is not None else self.rows)
        live = dict(extra or {})
        wall = live.pop("wall_time_s", None)
        doc = build_summary(
            mission=self.mission,
            result=result,
            reason=reason,
            exit_code=int(exit_code if exit_code is not None else for_result(result)),
            steps=entries,
            sim_time_s=now - t0,
            wall_time_s=0.0,
            seed=self.seed,
            extra={
                "backend": self.backend,
                "final_state": self.final_state,
                "ticks": n_ticks,
                "overruns": live.pop("overruns", None),
                "distance_m": distance if distance is not None else 0.0,
                "mission_sha256": self.mission_sha256,
                "started_utc": self.started_utc,
                "ended_utc": self.ended_utc,
                "software_version": self.software_version,
                "job": self.job,
                "robot": self.robot,
                **({"resumes": self.resumes} if self.resumes else {}),
                **({"run_id": self.run_id, "segment": self.segment} if self.run_id is not None else {}),
                **({"inputs": self.inputs} if self.inputs is not None else {}),
                **live,
            },
        )
        doc["wall_time_s"] = wall
        return json_safe(doc)  # type: ignore[no-any-return]


_RESUME_KEYS = (
    "checkpoint", "step", "attempt", "checkpoint_t_s", "checkpoint_distance_m", "stopped_t_s", "stopped_distance_m",
)

_HANDLERS = {
    "run_started": SummaryReducer._run_started,
    "mission_started": SummaryReducer._mission_started,
    "resumed": SummaryReducer._resumed,
    "step_entered": SummaryReducer._step_entered,
    "attempt_started": SummaryReducer._attempt_started,
    "detection": SummaryReducer._detection,
    "step_ended": SummaryReducer._step_ended,
    "transition": SummaryReducer._transition,
    "fault": SummaryReducer._stopped,
    "interrupted": SummaryReducer._stopped,
    "run_ended": SummaryReducer._run_ended,
}
