"""Where a run is, written to ``checkpoint.json`` so that ``run --resume RUN_DIR`` can go on.

The runner writes a checkpoint when the run starts, after every completed
step and whenever a retried step begins its next attempt (after the back-off),
each time atomically (temporary file + ``os.replace``), so the file on disk is
always one whole checkpoint even after SIGKILL. A checkpoint names the step
to resume with and the attempt to resume at, the per-step results so far
(attempts, reasons, detections), the time and odometry of the moment, and the
mission file's sha256: a resume with a different mission file is refused.

:func:`load_checkpoint` reads and checks one; :func:`last_row` reads the last
complete telemetry row (where the robot was when the run stopped, which may be
after the checkpoint). Semantics of a resume: docs/engine.md, "Checkpoint and
resume".
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from airo_mission.engine.reducer import SummaryReducer
from airo_mission.errors import ConfigError
from airo_mission.mission.loader import LoadedMission
from airo_mission.printable import printable
from airo_mission.telemetry.rows import COLUMNS
from airo_mission.telemetry.run_dir import EVENTS_FILE, SUMMARY_FILE, TELEMETRY_FILE

__all__ = [
    "CHECKPOINT_FILE",
    "CHECKPOINT_VERSION",
    "Checkpoint",
    "ResumeError",
    "write_checkpoint",
    "capture",
    "Checkpointer",
    "load_checkpoint",
    "last_row",
    "MAX_CHECKPOINT_BYTES",
    "READABLE_VERSIONS",
    "command_record",
]

CHECKPOINT_FILE = "checkpoint.json"
CHECKPOINT_VERSION = 3
#: Versions a resume reads: 2 (before run ids and recorded inputs) is read with those fields empty.
READABLE_VERSIONS = (2, 3)
#: A checkpoint holds a few hundred bytes per step; anything this large is not ours.
MAX_CHECKPOINT_BYTES = 4 * 1024 * 1024
_T_COL = COLUMNS.index("t_s")
_ODO_COL = COLUMNS.index("odometry_m")


class ResumeError(ConfigError):
    """A run directory cannot be resumed: no or damaged checkpoint, another mission file, nothing left.

    Examples: ``--resume`` names a directory without ``checkpoint.json``; the
    mission file was edited since the run (sha256 differs); the run already
    completed every step; the run was made with another backend.
    """


@dataclass
class Checkpoint:
    """One checkpoint document (see the module docstring); ``to_json``/``from_json`` round-trip."""

    mission: str
    mission_sha256: str
    backend: str
    seed: int | None
    seq: int
    reason: str
    resume_step: int
    resume_attempt: int
    state: str
    t_s: float
    distance_m: float
    t0_s: float
    entry_odometry_m: float
    ticks: int
    #: the mission's number of steps (the step records themselves are the run's events)
    n_steps: int
    #: when the resume step began (a retry checkpoint resumes mid-step: its start stays)
    resume_started_s: float | None = None
    resumes: list[dict[str, Any]] = field(default_factory=list)
    #: the run's id (made by its first segment) and the segment that wrote this checkpoint
    run_id: str = ""
    segment: int = 0
    #: the resolved inputs of the run (engine/identity.py): a resume must match them or is refused
    inputs: dict[str, Any] = field(default_factory=dict)
    #: the operator commands decided so far (as their events record them)
    commands: list[dict[str, Any]] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        doc: dict[str, Any] = {"version": CHECKPOINT_VERSION}
        doc.update(self.__dict__)
        doc["sim_time_s"] = self.t_s - self.t0_s
        doc["sha256"] = checksum(doc)
        return doc

    @classmethod
    def from_json(cls, doc: Any, where: Path) -> Checkpoint:
        if not isinstance(doc, dict) or doc.get("version") not in READABLE_VERSIONS:
            raise ResumeError(f"{where}: not a version-{CHECKPOINT_VERSION} checkpoint")
        if doc.get("sha256") != checksum(doc):
            raise ResumeError(
                f"{where}: checksum mismatch: the checkpoint was changed after it was written; "
                "it cannot be trusted to resume from"
            )
        try:
            cp = cls(**{name: convert(doc[name]) for name, convert in _REQUIRED.items()},
                     **{name: convert(doc.get(name)) for name, convert in _OPTIONAL.items()})
        except (KeyError, TypeError, ValueError) as exc:
            raise ResumeError(f"{where}: damaged checkpoint ({type(exc).__name__}: {exc})") from None
        cp.check(where)
        return cp

    def check(self, where: Path) -> None:
        """ResumeError when a field that parsed is out of its range (a damaged or hand-made checkpoint)."""
        if self.resume_step < 0 or self.resume_attempt < 1 or self.n_steps < self.resume_step:
            raise ResumeError(f"{where}: damaged checkpoint (step {self.resume_step}, attempt {self.resume_attempt})")
        numbers = {"t_s": self.t_s, "distance_m": self.distance_m, "t0_s": self.t0_s,
                   "entry_odometry_m": self.entry_odometry_m}
        bad = [k for k, v in numbers.items() if not math.isfinite(v)]
        if bad or self.t_s < self.t0_s or self.ticks < 0 or self.seq < 1 or self.segment < 0:
            raise ResumeError(
                f"{where}: damaged checkpoint (values {', '.join(bad) or 't_s/ticks/seq/segment'} out of range)"
            )
        if self.resume_started_s is not None and not math.isfinite(self.resume_started_s):
            raise ResumeError(f"{where}: damaged checkpoint (resume_started_s out of range)")


def _optional_float(value: Any) -> float | None:
    return None if value is None else float(value)


def _dicts(value: Any) -> list[dict[str, Any]]:
    if value is None:
        return []
    if not isinstance(value, list):
        raise TypeError(f"expected a list, got {type(value).__name__}")
    return [dict(r) for r in value]


def _mapping(value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise TypeError(f"expected a mapping, got {type(value).__name__}")
    return dict(value)


#: the checkpoint's fields and how each is read (a missing required one is a KeyError: damaged)
_REQUIRED: dict[str, Any] = {
    "mission": str, "mission_sha256": str, "backend": str, "seed": lambda v: None if v is None else int(v),
    "seq": int, "reason": str, "resume_step": int, "resume_attempt": int, "state": str, "t_s": float,
    "distance_m": float, "t0_s": float, "entry_odometry_m": float, "ticks": int, "n_steps": int,
}
_OPTIONAL: dict[str, Any] = {
    "resume_started_s": _optional_float, "resumes": _dicts, "run_id": lambda v: "" if v is None else str(v),
    "segment": lambda v: 0 if v is None else int(v), "inputs": _mapping, "commands": _dicts,
}


def capture(
    reducer: SummaryReducer,
    *,
    mission: str,
    mission_sha256: str,
    backend: str,
    seed: int | None,
    event: dict[str, Any],
    run_id: str = "",
    segment: int = 0,
    inputs: dict[str, Any] | None = None,
    commands: list[dict[str, Any]] | None = None,
) -> Checkpoint:
    """The checkpoint at a ``checkpoint`` event, from the summary reducer's fold of the run so far."""
    t_s = float(event.get("t_s") or 0.0)
    return Checkpoint(
        mission=mission,
        mission_sha256=mission_sha256,
        backend=backend,
        seed=seed,
        seq=int(event["seq"]),
        reason=str(event["reason"]),
        resume_step=int(event["resume_step"]),
        resume_attempt=int(event["resume_attempt"]),
        state=reducer.final_state,
        t_s=t_s,
        distance_m=float(event.get("distance_m") or 0.0),
        t0_s=reducer.t0_s if reducer.t0_s is not None else t_s,
        entry_odometry_m=reducer.entry_odometry_m,
        ticks=int(event.get("tick", 0)),
        n_steps=len(reducer.steps),
        resume_started_s=_started(reducer, int(event["resume_step"])),
        resumes=[dict(r) for r in reducer.resumes],
        run_id=run_id,
        segment=segment,
        inputs=dict(inputs or {}),
        commands=list(commands or []),
    )


def _started(reducer: SummaryReducer, step: int) -> float | None:
    return reducer.steps[step].started_s if 0 <= step < len(reducer.steps) else None


class Checkpointer:
    """Observer that writes ``checkpoint.json`` at every ``checkpoint`` event (registered after the reducer)."""

    def __init__(self, run_dir: Path, reducer: SummaryReducer, commands: list[dict[str, Any]] | None = None, *,
                 durable: bool = True, **identity: Any) -> None:
        self.run_dir = run_dir
        self.reducer = reducer
        #: fsync each checkpoint (a real-time run: a power cut must not lose it); see write_checkpoint
        self.durable = durable
        self.identity = identity
        #: the operator commands decided so far (a resumed run's earlier ones first)
        self.commands: list[dict[str, Any]] = list(commands or [])

    def event(self, record: dict[str, Any]) -> None:
        name = record.get("event")
        if name == "operator_command":
            self.commands.append(command_record(record))
        elif name == "checkpoint":
            write_checkpoint(self.run_dir, capture(self.reducer, event=record, commands=self.commands,
                                                   **self.identity), durable=self.durable)


def command_record(event: dict[str, Any]) -> dict[str, Any]:
    """What a checkpoint keeps of an ``operator_command`` event."""
    return {k: event.get(k) for k in ("t_s", "distance_m", "command", "args", "source", "accepted", "reason",
                                      "segment")}


def checksum(doc: dict[str, Any]) -> str:
    """sha256 of the checkpoint's canonical JSON without its own ``sha256`` field."""
    body = {k: v for k, v in doc.items() if k != "sha256"}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def write_checkpoint(run_dir: Path, checkpoint: Checkpoint, *, durable: bool = True) -> Path:
    """Write ``checkpoint.json`` atomically: a reader sees the old or the new one, never half.

    The rename alone makes it atomic for every process (a crash or a kill
    leaves the old or the new file); ``durable`` adds an fsync so that a power
    cut does not lose it either. A simulated run passes False: it is re-run,
    not recovered, and the fsyncs were a third of a course-D dry-run's time.
    """
    path = run_dir / CHECKPOINT_FILE
    tmp = path.with_name(CHECKPOINT_FILE + ".tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(checkpoint.to_json(), f, indent=1, allow_nan=False)
            f.write("\n")
            f.flush()
            if durable:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)  # never a stray .tmp beside the record (a full disk)
        raise
    return path


def load_checkpoint(run_dir: Path, loaded: LoadedMission) -> Checkpoint:
    """The run directory's checkpoint, checked against the mission file about to be resumed."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ResumeError(f"--resume {run_dir}: not a run directory")
    path = run_dir / CHECKPOINT_FILE
    if not path.is_file():
        raise ResumeError(f"--resume {run_dir}: no {CHECKPOINT_FILE}; this directory holds no resumable run")
    if path.stat().st_size > MAX_CHECKPOINT_BYTES:
        raise ResumeError(f"{path}: larger than {MAX_CHECKPOINT_BYTES} bytes; not a checkpoint")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except RecursionError:
        raise ResumeError(f"{path}: unreadable checkpoint (nested too deeply)") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ResumeError(f"{path}: unreadable checkpoint ({exc})") from None
    cp = Checkpoint.from_json(doc, path)
    if cp.mission_sha256 != loaded.sha256:
        raise ResumeError(
            f"--resume {run_dir}: mission file {loaded.path} (sha256 {loaded.sha256[:12]}…) is not the one this "
            f"run was made with (sha256 {cp.mission_sha256[:12]}…, mission '{cp.mission}')"
        )
    if cp.n_steps != len(loaded.mission.steps):
        raise ResumeError(f"{path}: {cp.n_steps} steps recorded, the mission has {len(loaded.mission.steps)}")
    _check_against_events(run_dir, cp, path)
    if cp.resume_step >= cp.n_steps:
        raise ResumeError(f"--resume {run_dir}: nothing to resume, all {cp.n_steps} steps completed")
    summary = run_dir / SUMMARY_FILE
    if summary.is_file():
        _check_result(run_dir, summary)
    return cp


def _check_result(run_dir: Path, summary: Path) -> None:
    """A run that ended on its own (completed, or aborted by a step) has nothing to go on with.

    An aborted step used its retry budget (or failed in a way that is not
    retried): resuming it would try its last attempt again, beyond the budget.
    Stopped (interrupted), faulted or killed runs resume.
    """
    try:
        doc = json.loads(summary.read_text(encoding="utf-8"))
        result, reason = doc.get("result"), doc.get("reason")
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError):
        return  # a damaged summary is rewritten at the end of the resumed run
    if result == "completed":
        raise ResumeError(f"--resume {run_dir}: the run completed; nothing to resume")
    if result == "aborted":
        raise ResumeError(
            f"--resume {run_dir}: the run ended aborted ({printable(str(reason))[:200]}): its step ended on its "
            "own, and a resume would try its last attempt again beyond the retry budget; run the mission again"
        )


def _check_against_events(run_dir: Path, cp: Checkpoint, path: Path) -> None:
    """The checkpoint must be the last one ``events.jsonl`` recorded (same seq, step and attempt).

    The file is written just before its event line, so a run stopped between
    the two leaves a checkpoint one ahead of the events: that one is accepted.
    """
    events = run_dir / EVENTS_FILE
    if not events.is_file():
        return
    last: dict[str, Any] | None = None
    try:
        with open(events, "rb") as f:
            for raw in f:
                if b'"checkpoint"' not in raw or not raw.endswith(b"\n"):
                    continue
                try:
                    doc = json.loads(raw)
                except (ValueError, RecursionError):
                    continue
                if isinstance(doc, dict) and doc.get("event") == "checkpoint":
                    last = doc
    except OSError as exc:
        raise ResumeError(f"{events}: cannot read ({exc.strerror or exc})") from None
    if last is None:
        return
    recorded = (last.get("seq"), last.get("resume_step"), last.get("resume_attempt"))
    if isinstance(recorded[0], int) and cp.seq == recorded[0] + 1:
        return  # written just before its event line, and the run stopped in between
    if recorded != (cp.seq, cp.resume_step, cp.resume_attempt):
        raise ResumeError(
            f"{path}: does not match the run's events (events.jsonl's last checkpoint is seq {recorded[0]}, "
            f"step {recorded[1]}, attempt {recorded[2]}; the file says seq {cp.seq}, step {cp.resume_step}, "
            f"attempt {cp.resume_attempt}); it cannot be trusted to resume from"
        )


def last_row(run_dir: Path) -> tuple[int, float, float] | None:
    """(rows, t_s, odometry_m) of telemetry.csv's last complete row, or None when it has no row.

    ``rows`` counts complete data rows; a partial last line (a crash while
    writing) is not counted (the recorder trims it before appending).
    """
    path = Path(run_dir) / TELEMETRY_FILE
    if not path.is_file():
        return None
    from collections import deque

    tail: deque[bytes] = deque(maxlen=64)  # streamed: a day's telemetry is ~130 MB (it was read whole, then split)
    lines = -1  # the header is not a row
    with open(path, "rb") as f:
        for raw in f:
            if not raw.endswith(b"\n"):
                break  # the piece after the last newline is partial
            lines += 1
            if lines > 0:
                tail.append(raw)
    rows = max(0, lines)
    if rows == 0:
        return None
    for line in reversed(tail):
        cells = line.decode("utf-8", "replace").rstrip("\r\n").split(",")
        try:
            return rows, float(cells[_T_COL]), float(cells[_ODO_COL])
        except (IndexError, ValueError):
            continue
    return None
