"""The ``summary.json`` document of DESIGN.md, plus a top-level and per-step ``reason``.

``{"mission", "result", "reason", "exit_code", "steps": [{"index", "kind",
"result", "reason", "attempts", "duration_s", "detections": [{"t_s",
"distance_m", "delta_psi2_deg", ...}]}], "sim_time_s", "wall_time_s",
"seed", ...}``. ``wall_time_s`` is the only wall-clock value of a run; it is
kept out of ``telemetry.csv`` so that file stays reproducible.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from airo_mission.telemetry.recorder import json_safe

__all__ = ["build_summary", "step_entry", "RESULTS"]

RESULTS = ("completed", "aborted", "faulted", "interrupted")


def step_entry(
    index: int,
    kind: str,
    result: str,
    reason: str,
    attempts: int,
    started_s: float | None,
    ended_s: float | None,
    detections: Sequence[dict[str, Any]],
) -> dict[str, Any]:
    duration = (ended_s - started_s) if started_s is not None and ended_s is not None else 0.0
    return {
        "index": index,
        "kind": kind,
        "result": result,
        "reason": reason,
        "attempts": attempts,
        "duration_s": round(duration, 6),
        "started_s": None if started_s is None else round(started_s, 6),
        "detections": [json_safe(dict(d)) for d in detections],
    }


def build_summary(
    *,
    mission: str,
    result: str,
    reason: str,
    exit_code: int,
    steps: list[dict[str, Any]],
    sim_time_s: float,
    wall_time_s: float,
    seed: int | None,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    if result not in RESULTS:
        raise ValueError(f"result must be one of {RESULTS}, got '{result}'")
    doc: dict[str, Any] = {
        "mission": mission,
        "result": result,
        "reason": reason,
        "exit_code": exit_code,
        "steps": steps,
        "sim_time_s": round(sim_time_s, 6),
        "wall_time_s": round(wall_time_s, 6),
        "seed": seed,
    }
    doc.update(json_safe(extra or {}))
    return doc
