"""What a run produced: the summary document, the exit code, where its files are."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["RunResult"]


@dataclass
class RunResult:
    """What a run produced; ``summary`` is the summary.json document."""

    summary: dict[str, Any]
    exit_code: int
    run_dir: Path | None
    ground_truth: dict[str, Any] | None
    events: list[dict[str, Any]] = field(default_factory=list)
    telemetry_lines: list[str] = field(default_factory=list)
    #: the summary could not be written (one line naming the path and the cause), exit code 3
    recording_error: str | None = None

    @property
    def result(self) -> str:
        return str(self.summary["result"])
