"""Shared by the console tests: a live session ticking in a thread at a pace the tests can follow."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

from airo_mission.engine.session import RunResult, Session
from airo_mission.mission.loader import load_mission
from airo_mission.operator.console.live import LiveSource

ROOT = Path(__file__).resolve().parent.parent
TOKEN = "test-token-0123456789"


class PacedRun:
    """A simulated session with a console source; ``start()`` runs it in a thread, ~``pace_s`` per tick."""

    def __init__(self, mission: str = "course-A.yaml", pace_s: float = 0.004, out_dir: Path | None = None) -> None:
        self.session = Session(load_mission(ROOT / "missions" / mission), backend_name="sim",
                               record=out_dir is not None, out_dir=out_dir)
        self.source = LiveSource(self.session)
        self.session.subscribe(self.source)
        self.pace_s = pace_s
        self.result: RunResult | None = None
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        self.result = self.session.run(idle=lambda _next: time.sleep(self.pace_s))

    def start(self) -> PacedRun:
        self.thread.start()
        return self

    def wait_until(self, predicate: Any, timeout_s: float = 120.0) -> None:
        deadline = time.monotonic() + timeout_s
        while not predicate():
            assert time.monotonic() < deadline, "condition not reached"
            assert self.thread.is_alive() or predicate(), "the run ended first"
            time.sleep(0.01)

    def join(self, timeout_s: float = 300.0) -> RunResult:
        self.thread.join(timeout_s)
        assert not self.thread.is_alive() and self.result is not None
        return self.result
