"""``command``: run a configured external program at the stop (a camera grabber, a gauge reader).

The program gets the stop's label and distance along the pipe [m] as its last
two arguments; its stdout is stored as ``<stem>.txt``. A program that fails,
cannot start or runs past ``timeout_s`` is recorded as a failed capture; the
mission goes on. The program is run without a shell (the mission's words are
arguments, never a command line).
"""

from __future__ import annotations

import os
import subprocess
from typing import ClassVar

from pydantic import Field

from airo_mission.captures import (
    Capture,
    CaptureParams,
    CaptureRequest,
    CaptureResult,
    capture_stem,
)

__all__ = ["CommandCapture"]


class CommandParams(CaptureParams):
    argv: list[str] = Field(min_length=1, max_length=50, description="the program and its first arguments")
    timeout_s: float = Field(10.0, gt=0, le=600, description="how long it may run")


class CommandCapture(Capture):
    Params: ClassVar[type[CommandParams]] = CommandParams
    name: ClassVar[str] = "command"

    def __init__(self, params: CommandParams) -> None:  # type: ignore[override]
        super().__init__(params)
        self.timeout_s = params.timeout_s

    def capture(self, request: CaptureRequest) -> CaptureResult:
        p = self.params
        assert isinstance(p, CommandParams)
        argv = [*p.argv, request.label, f"{request.distance_m:.3f}"]
        try:
            done = subprocess.run(argv, capture_output=True, timeout=p.timeout_s, stdin=subprocess.DEVNULL,
                                  check=False)
        except subprocess.TimeoutExpired:
            return CaptureResult(False, (), f"{p.argv[0]} ran past timeout_s {p.timeout_s:g} s and was stopped")
        except OSError as exc:
            return CaptureResult(False, (), f"{p.argv[0]} could not start: {exc.strerror or exc}")
        files: tuple[str, ...] = ()
        if request.run_dir is not None and done.stdout:
            out = capture_stem(request).with_suffix(".txt")
            tmp = f"{out}.tmp"
            with open(tmp, "wb") as f:
                f.write(done.stdout)
            os.replace(tmp, out)
            files = (str(out.relative_to(request.run_dir)),)
        if done.returncode != 0:
            tail = done.stderr.decode("utf-8", "replace").strip().splitlines()[-1:] or [""]
            return CaptureResult(False, files, f"{p.argv[0]} exited {done.returncode}: {tail[0][:200]}")
        return CaptureResult(True, files)
