"""What a run produces: the per-step records, the summary.json document, the RunResult.

Kept apart from the runner's tick loop: the summary is assembled once, at the
end of a run (or after a fault), from the runner's state.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from airo_mission.telemetry.summary import build_summary, step_entry

if TYPE_CHECKING:
    from airo_mission.engine.runner import Runner

__all__ = ["EXIT_CODES", "RunResult", "StepRecord", "runner_summary"]

EXIT_CODES = {"completed": 0, "aborted": 1, "faulted": 3}


@dataclass
class RunResult:
    """What a run produced; ``summary`` is the summary.json document."""

    summary: dict[str, Any]
    exit_code: int
    run_dir: Path | None
    ground_truth: dict[str, Any] | None
    events: list[dict[str, Any]] = field(default_factory=list)
    telemetry_lines: list[str] = field(default_factory=list)

    @property
    def result(self) -> str:
        return str(self.summary["result"])


@dataclass
class StepRecord:
    """How one step of the mission ended (or that it was not reached)."""

    result: str = "not_reached"
    reason: str = ""
    started_s: float | None = None
    ended_s: float | None = None


def runner_summary(runner: Runner) -> dict[str, Any]:
    """The summary.json document (DESIGN.md) from a runner's state, finished or not."""
    steps = []
    for i, (step, rec) in enumerate(zip(runner.steps, runner.records, strict=True)):
        ended = rec.ended_s if rec.ended_s is not None else (runner.ctx.t_s if rec.started_s is not None else None)
        steps.append(
            step_entry(i, runner.plan.kinds[i], rec.result, rec.reason, step.attempts, rec.started_s, ended, step.detections)
        )
    result = runner.result or "faulted"
    t0 = runner.t0_s if runner.t0_s is not None else runner.ctx.t_s
    wall_start = runner._wall_start
    return build_summary(
        mission=runner.mission.name,
        result=result,
        reason=runner.reason or ("run did not finish" if runner.result is None else ""),
        exit_code=runner.exit_code if runner.exit_code is not None else EXIT_CODES["faulted"],
        steps=steps,
        sim_time_s=runner.ctx.t_s - t0,
        wall_time_s=time.perf_counter() - wall_start if wall_start else 0.0,
        seed=runner.seed,
        extra={
            "backend": type(runner.backend).__name__,
            "final_state": runner.model.state,
            "ticks": runner.ticks,
            "overruns": runner.clock.overruns,
            "distance_m": runner.ctx.odometry_m,
            "mission_sha256": runner.plan.loaded.sha256,
            **({"resumes": runner.resume_records} if runner.resume_records else {}),
        },
    )
