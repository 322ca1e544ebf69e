"""Inspection-stop captures: what an ``inspect`` step records at its stop (a camera frame, a measurement).

A capture plugin is found by name through the entry-point group
``airo_mission.captures`` (built-ins: ``snapshot``, ``command``), configured
in the mission (``inspect: {label, capture: {NAME: {params}}, code, note}``)
and called once at the stop with a :class:`CaptureRequest`. It writes files
into the run directory's ``captures/`` folder and returns a
:class:`CaptureResult`; a capture that fails (or overruns its time) is
recorded as failed and the mission goes on. In simulated time a capture runs
at the stop before the dwell starts (simulated time does not move, so a
dry-run stays deterministic); on the wall clock it runs beside the control
loop, and the stop lasts until it ends or its timeout passes.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from pydantic import BaseModel, ConfigDict

__all__ = ["Capture", "CaptureParams", "CaptureRequest", "CaptureResult", "CAPTURES_DIR", "capture_stem"]

#: Where captures go inside a run directory.
CAPTURES_DIR = "captures"


class CaptureParams(BaseModel):
    """Base of every capture's parameter model: unknown keys are errors."""

    model_config = ConfigDict(extra="forbid", frozen=True)


@dataclass(frozen=True)
class CaptureRequest:
    """One inspection stop, as a capture sees it."""

    label: str
    step: int
    t_s: float
    distance_m: float
    #: the run directory (None: a run recorded in memory; a capture then writes nothing)
    run_dir: Path | None
    code: str | None = None
    note: str | None = None
    #: the newest telemetry rows (oldest first), for a capture that shows the last seconds
    recent_rows: Callable[[], Sequence[Any]] = field(default=lambda: ())


@dataclass(frozen=True)
class CaptureResult:
    """What a capture stored (paths relative to the run directory) and whether it worked."""

    ok: bool
    files: tuple[str, ...] = ()
    message: str = ""


class Capture:
    """Base of a capture plugin: ``Params`` configures it, ``capture(request)`` does it (may block)."""

    Params: ClassVar[type[BaseModel]] = CaptureParams
    name: ClassVar[str] = "capture"
    #: how long a stop waits for this capture on the wall clock before it counts as failed [s]
    timeout_s: float = 30.0

    def __init__(self, params: BaseModel) -> None:
        self.params = params

    def capture(self, request: CaptureRequest) -> CaptureResult:
        raise NotImplementedError


def capture_stem(request: CaptureRequest) -> Path:
    """``captures/step<N>-<label>`` inside the run directory (the label made file-name safe)."""
    assert request.run_dir is not None
    slug = re.sub(r"[^A-Za-z0-9._-]+", "-", request.label).strip("-")[:60] or "stop"
    folder = request.run_dir / CAPTURES_DIR
    folder.mkdir(exist_ok=True)
    return folder / f"step{request.step}-{slug}"
