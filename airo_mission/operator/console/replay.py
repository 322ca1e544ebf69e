"""The console's view of a finished run (``airo-mission view RUN_DIR``): read-only, any moment of it.

``state(t_s)`` folds the run's events up to ``t_s`` and takes the row at
that time, with the same fold as a live run; the page's timeline slider
asks for it. Nothing can be commanded (HTTP 403).
"""

from __future__ import annotations

import asyncio
import bisect
from pathlib import Path
from typing import Any

from airo_mission.engine.view import fold
from airo_mission.errors import AiroMissionError
from airo_mission.operator.console.fold import COMMAND_NAMES, ConsoleFold
from airo_mission.operator.console.graph import graph_doc, graph_from_record
from airo_mission.telemetry.channels import row_message
from airo_mission.telemetry.recorded import read_run
from airo_mission.telemetry.run_dir import MISSION_FILE

__all__ = ["ReplaySource", "READ_ONLY"]

READ_ONLY = "read-only: this is a finished run (airo-mission view)"
#: rows the page gets for its plots: one per 100 ms of run time, like a live console
HISTORY_PERIOD_S = 0.1


class ReplaySource:
    """A run directory as a console source (ConfigError when it is not a readable run directory)."""

    read_only = True
    live = False
    ended = True

    def __init__(self, run_dir: Path) -> None:
        self.run_dir = Path(run_dir)
        self.mission, self.rows, self.events = read_run(self.run_dir)
        self.view = fold(self.events)  # the run's one fold: its step kinds, its transitions
        self.kinds = list(self.view.kinds)
        self.mission = self.mission or self.run_dir.name
        self._times = [r.t_s for r in self.rows]
        self._event_times = [_t(e) for e in self.events]
        self._graph = self._make_graph()

    def _make_graph(self) -> dict[str, Any]:
        try:
            from airo_mission.engine.plan import make_plan
            from airo_mission.mission.loader import load_mission

            plan = make_plan(load_mission(self.run_dir / MISSION_FILE))
            return graph_doc(plan.spec, list(plan.kinds), self.mission)
        except (AiroMissionError, OSError):
            # the copy's pipe file or plugins are not here: the states the run went through
            return graph_from_record([r.state for r in self.rows], self.view.transitions, self.kinds)

    def state(self, t_s: float | None = None) -> dict[str, Any]:
        fold = ConsoleFold(self.mission, list(self.kinds))
        if t_s is None:
            t_s = self._times[-1] if self._times else float("inf")
        n = bisect.bisect_right(self._event_times, t_s)
        for e in self.events[:n]:
            fold.event(e)
        i = bisect.bisect_right(self._times, t_s) - 1
        fold.row = self.rows[i] if i >= 0 else None
        doc = fold.doc(dict.fromkeys(COMMAND_NAMES, READ_ONLY), read_only=True, live=False)
        doc["events_until"] = n
        return doc

    def graph(self) -> dict[str, Any]:
        return self._graph

    def history(self) -> dict[str, Any]:
        rows, next_t = [], float("-inf")
        last = len(self.rows) - 1
        for i, r in enumerate(self.rows):
            # 10 Hz, and every state's last row (a detection's peak), as a live console publishes them
            if r.t_s >= next_t - 1e-6 or i == last or self.rows[i + 1].state != r.state:
                rows.append(row_message(r))
                next_t = r.t_s + HISTORY_PERIOD_S
        return {"live": False, "rows": rows, "events": self.events,
                "t_range_s": [self._times[0], self._times[-1]] if self._times else [0.0, 0.0]}

    def subscribe(self) -> asyncio.Queue[str | None]:
        q: asyncio.Queue[str | None] = asyncio.Queue()
        q.put_nowait(None)  # nothing more will happen in a finished run
        return q

    def unsubscribe(self, q: asyncio.Queue[str | None]) -> None:
        pass

    def close(self) -> None:
        pass

    def command(self, name: Any, args: Any) -> Any:  # pragma: no cover - the app refuses before
        raise PermissionError(READ_ONLY)


def _t(e: dict[str, Any]) -> float:
    t = e.get("t_s")
    return float(t) if isinstance(t, int | float) and not isinstance(t, bool) else float("-inf")
