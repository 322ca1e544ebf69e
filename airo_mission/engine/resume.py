"""Resuming a run from its checkpoint: what is restored, and how the new frames join the old ones.

A resumed run goes on in the same run directory. The engine restores the
steps before the checkpoint's step (results, reasons, attempts, detections)
and enters the checkpoint's step at the checkpoint's attempt (a step
interrupted midway starts again from its beginning). The backend is a fresh
one. A real robot is wherever it stopped and its odometry goes on from there.
A fresh simulation would start at the pipe's entry and cannot be placed
mid-pipe, so :func:`airo_mission.engine.session.catch_up` first re-drives it
silently, with the same mission and seed, to where the checkpoint's step (and
attempt) begins: the simulated robot resumes at the checkpoint's place with
the physical state an uninterrupted run has there. Frame times are shifted by
a constant (:class:`FrameShift`) so that time goes on from the last recorded
telemetry row; odometry is the backend's own. Files a backend wrote into the run
directory (a CAN frame log) are kept under a segment name
(``frames.blf`` → ``frames.part1.blf``) so the resumed backend cannot
overwrite them. docs/engine.md, "Checkpoint and resume", says what this
means per backend.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from airo_mission.backends.base import Backend, Command, SensorFrame
from airo_mission.engine.checkpoint import (
    CHECKPOINT_FILE,
    Checkpoint,
    ResumeError,
    last_row,
    load_checkpoint,
)
from airo_mission.engine.reducer import SummaryReducer
from airo_mission.mission.loader import LoadedMission
from airo_mission.telemetry.rows import COLUMNS
from airo_mission.telemetry.run_dir import EVENTS_FILE, MISSION_FILE, SUMMARY_FILE, TELEMETRY_FILE

__all__ = ["FrameShift", "ShiftedBackend", "ResumePoint", "prepare_resume", "set_aside_backend_files", "ENGINE_FILES",
           "earlier_events", "check_steps_before"]

#: The engine's own files in a run directory (appended to or rewritten by a resume).
ENGINE_FILES = frozenset({
    MISSION_FILE, TELEMETRY_FILE, EVENTS_FILE, SUMMARY_FILE, CHECKPOINT_FILE,
    # rewritten at the end of every segment from the whole run (observations), or kept as they are
    "observations.csv", "observations.json", "pipe.yaml", "job.json", "summary.previous.json",
})


class FrameShift:
    """A constant offset on ``t_s``, fixed at the first frame after the resume.

    The first frame lands one period after the last recorded row; every later
    frame keeps its time from the first, so telemetry time never runs back.
    """

    __slots__ = ("last_t_s", "period_s", "time_offset_s")

    def __init__(self, last_t_s: float, period_s: float) -> None:
        self.last_t_s = last_t_s
        self.period_s = period_s
        self.time_offset_s: float | None = None

    def apply(self, frame: SensorFrame) -> SensorFrame:
        if self.time_offset_s is None:
            self.time_offset_s = self.last_t_s + self.period_s - frame.t_s
        return replace(frame, t_s=frame.t_s + self.time_offset_s)


class ShiftedBackend(Backend):
    """The resumed run's backend with :class:`FrameShift` applied to every frame it reads.

    Everything else goes to the wrapped backend unchanged (attributes too),
    so the runner's tick knows nothing of resumes.
    """

    def __init__(self, inner: Backend, shift: FrameShift) -> None:
        self.inner = inner
        self.shift = shift
        self.period_s = inner.period_s
        self.simulated_time = inner.simulated_time
        self.noisy_sensors = inner.noisy_sensors

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def open(self) -> None:
        self.inner.open()

    def read(self) -> SensorFrame:
        return self.shift.apply(self.inner.read())

    def send(self, command: Command) -> None:
        self.inner.send(command)

    def safe_stop(self) -> None:
        self.inner.safe_stop()

    def close(self) -> None:
        self.inner.close()

    def ground_truth(self) -> dict[str, Any] | None:
        return self.inner.ground_truth()


@dataclass
class ResumePoint:
    """A checked checkpoint plus what the run directory says about the moment the run stopped."""

    run_dir: Path
    checkpoint: Checkpoint
    #: complete telemetry rows already recorded
    rows: int
    last_t_s: float
    last_odometry_m: float
    #: backend files renamed out of the way: (old name, new name)
    set_aside: list[tuple[str, str]] = field(default_factory=list)

    @property
    def step(self) -> int:
        return self.checkpoint.resume_step

    @property
    def attempt(self) -> int:
        return self.checkpoint.resume_attempt

    def record(self) -> dict[str, Any]:
        """This resume, as kept in later checkpoints and the summary's ``resumes`` list."""
        return {
            "checkpoint": self.checkpoint.seq,
            "step": self.step,
            "attempt": self.attempt,
            "checkpoint_t_s": self.checkpoint.t_s,
            "checkpoint_distance_m": self.checkpoint.distance_m,
            "stopped_t_s": self.last_t_s,
            "stopped_distance_m": self.last_odometry_m,
        }


def _check_columns(run_dir: Path) -> None:
    """Appending rows of another layout under the file's header would make it unreadable."""
    path = run_dir / TELEMETRY_FILE
    if not path.is_file():
        return
    with open(path, encoding="utf-8", errors="replace") as f:
        header = f.readline().rstrip("\n")
    if header and tuple(header.split(",")) != COLUMNS:
        raise ResumeError(
            f"--resume {run_dir}: its telemetry.csv has the columns of another airo-mission version "
            f"({len(header.split(','))} columns, this one writes {len(COLUMNS)}); resume it with the version "
            "that made it"
        )


def prepare_resume(run_dir: Path, loaded: LoadedMission) -> ResumePoint:
    """Load and check the checkpoint (ResumeError on any problem); nothing is changed on disk yet."""
    run_dir = Path(run_dir)
    cp = load_checkpoint(run_dir, loaded)
    _check_columns(run_dir)
    tail = last_row(run_dir)
    if tail is None:
        rows, last_t, last_odo = 0, cp.t_s, cp.distance_m
    else:
        rows, last_t, last_odo = tail
    return ResumePoint(run_dir, cp, rows, last_t, last_odo)


def set_aside_backend_files(point: ResumePoint) -> list[tuple[str, str]]:
    """Rename files that are not the engine's (``frames.blf`` → ``frames.part<N>.blf``)."""
    segment = len(point.checkpoint.resumes) + 1
    moved: list[tuple[str, str]] = []
    for path in sorted(point.run_dir.iterdir()):
        if not path.is_file() or path.name in ENGINE_FILES or path.name.endswith(".tmp") or ".part" in path.name:
            continue
        target = path.with_name(f"{path.stem}.part{segment}{path.suffix}")
        path.replace(target)
        moved.append((path.name, target.name))
    point.set_aside = moved
    return moved


def earlier_events(run_dir: Path) -> list[dict[str, Any]]:
    """The complete lines of a run directory's ``events.jsonl`` (a torn last line is skipped)."""
    path = run_dir / EVENTS_FILE
    if not path.is_file():
        return []
    out = []
    with open(path, "rb") as f:
        for raw in f:
            if not raw.endswith(b"\n"):
                continue
            try:
                doc = json.loads(raw)
            except (ValueError, RecursionError):
                continue
            if isinstance(doc, dict) and isinstance(doc.get("event"), str):
                out.append(doc)
    return out


def check_steps_before(reducer: SummaryReducer, point: ResumePoint) -> None:
    """Every step before the checkpoint's completed in the run's own events (a checkpoint skips none)."""
    k = point.step
    steps = reducer.steps
    if len(steps) != point.checkpoint.n_steps:
        raise ResumeError(f"--resume {point.run_dir}: its events.jsonl does not describe this mission's steps")
    bad = next((i for i in range(k) if steps[i].result not in ("completed", "skipped")), None)
    if bad is not None:
        raise ResumeError(
            f"--resume {point.run_dir}: the checkpoint resumes at step {k} but step {bad} did not complete "
            f"({steps[bad].result}) in the run's events; it cannot be trusted to resume from"
        )
