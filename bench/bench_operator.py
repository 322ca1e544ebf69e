"""Operator benchmark: command-to-robot latency over CAN, and what the live view costs per tick.

Prints one JSON document:

- ``command_latency_ms`` {p50, p95, max, n} and ``command_latency_ticks_p95``:
  wall time from ``session.command("hold"/"resume")`` (from another thread,
  at random moments) to the engine's ``send()`` of the first command that
  carries it (wheel speed 0 for a hold), over the emulated CAN path in real
  time (``run --backend can --emulate``). Target: ≤ 1 tick (50 ms).
- ``realtime_lateness_ms_with_live_view`` {p50, p99}: how late ticks start on
  the wall clock while the live view draws (``dry-run --realtime``).
  Target: p99 ≤ 1 ms.
- ``live_view_ms_per_tick`` and ``status_lines_ms_per_tick``: a dry-run of
  course D with the rich live view drawing (into a string buffer, at its
  4 Hz) or the status lines, against the same dry-run without, per tick,
  best of ``--repeats``. Target: ≤ 0.1 ms.

Usage: ``python bench/bench_operator.py [--commands N] [--repeats N]``.
"""

from __future__ import annotations

import argparse
import io
import json
import random
import statistics
import threading
import time
from pathlib import Path
from typing import Any

from rich.console import Console

from airo_mission.backends.can.sil import sil_backend
from airo_mission.engine.clock import WallClock
from airo_mission.engine.session import Session
from airo_mission.mission.loader import load_mission, load_mission_text
from airo_mission.operator.live_view import LiveView, StatusLines
from airo_mission.operator.snapshot import Snapshot

ROOT = Path(__file__).resolve().parent.parent

LONG = """\
version: 1
name: bench-operator
steps:
  - straight: {distance_m: 3.0}
"""


class SendTimes:
    """Wraps a backend's send: the wall time and command of every send."""

    def __init__(self, backend: Any) -> None:
        self.backend = backend
        self.sends: list[tuple[float, Any]] = []
        inner = backend.send

        def send(command: Any) -> None:
            inner(command)
            self.sends.append((time.perf_counter(), command))

        backend.send = send


def command_latency(n: int, seed: int = 7) -> dict[str, Any]:
    loaded = load_mission_text(LONG, "<bench-operator>")
    backend = sil_backend(loaded)
    times = SendTimes(backend)
    session = Session(loaded, backend=backend, backend_name="can", record=False)
    issued: list[tuple[float, str]] = []
    rng = random.Random(seed)

    def operator() -> None:
        time.sleep(1.0)
        for k in range(n):
            time.sleep(rng.uniform(0.2, 0.4))
            name = "hold" if k % 2 == 0 else "resume"
            issued.append((time.perf_counter(), name))
            session.command(name, source="bench").result(timeout=5)

    thread = threading.Thread(target=operator, daemon=True)
    thread.start()
    session.build()
    runner = session.runner
    assert runner is not None
    runner.start()
    runner.run(until=lambda: not thread.is_alive())
    if runner.state.result is None:
        runner.interrupt()  # the benchmark is over: brake and end
    runner.close()
    latencies = []
    for t_cmd, name in issued:
        want_stopped = name == "hold"
        after = [t for t, c in times.sends if t >= t_cmd and (abs(c.wheel_speed_mps) < 1e-12) == want_stopped]
        if after:
            latencies.append((after[0] - t_cmd) * 1e3)
    latencies.sort()
    p95 = latencies[min(len(latencies) - 1, int(0.95 * len(latencies)))]
    return {
        "n": len(latencies),
        "p50": round(statistics.median(latencies), 2),
        "p95": round(p95, 2),
        "max": round(latencies[-1], 2),
        "ticks_p95": round(p95 / 50.0, 3),
    }


class LateClock(WallClock):
    """The wall clock, recording how late each tick starts after its deadline."""

    def __init__(self) -> None:
        super().__init__()
        self.late_ms: list[float] = []

    def sleep_until(self, t_s: float) -> None:
        super().sleep_until(t_s)
        self.late_ms.append(max(0.0, (time.monotonic() - t_s) * 1e3))


def realtime_lateness(seconds: float) -> dict[str, float]:
    """A dry-run on the wall clock with the live view drawing: lateness of the tick starts."""
    text = LONG.replace("3.0", str(round(seconds * 0.05, 3)))
    session = Session(load_mission_text(text, "<bench-operator>"), record=False, clock=(clock := LateClock()))
    snapshot = Snapshot("bench", ["straight"])
    session.subscribe(snapshot)
    with LiveView(session, snapshot, keys=False, console=Console(file=io.StringIO(), width=140)) as view:
        session.run(idle=view.idle)
    late = sorted(clock.late_ms)
    return {"p50": round(statistics.median(late), 3), "p99": round(late[int(0.99 * (len(late) - 1))], 3),
            "ticks": len(late), "overruns": clock.overruns}


def per_tick_ms(monitor: str | None, repeats: int) -> float:
    loaded = load_mission(ROOT / "missions" / "course-D.yaml")
    best = float("inf")
    for _ in range(repeats):
        session = Session(loaded, record=False, seed=4)
        snapshot = Snapshot(loaded.mission.name, [])
        idle = None
        view = None
        if monitor is not None:
            session.subscribe(snapshot)
            if monitor == "live":
                view = LiveView(session, snapshot, keys=False, console=Console(file=io.StringIO(), width=140))
            else:
                view = StatusLines(session, snapshot, out=io.StringIO())
            idle = view.idle
        t = time.perf_counter()
        if isinstance(view, LiveView):
            with view:
                result = session.run(idle=idle)
        else:
            result = session.run(idle=idle)
        best = min(best, (time.perf_counter() - t) * 1e3 / result.summary["ticks"])
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--commands", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--realtime-s", type=float, default=10.0, help="wall-clock seconds of the lateness run")
    args = ap.parse_args()
    base = per_tick_ms(None, args.repeats)
    live = per_tick_ms("live", args.repeats)
    lines = per_tick_ms("lines", args.repeats)
    latency = command_latency(args.commands)
    lateness = realtime_lateness(args.realtime_s)
    doc = {
        "command_latency_ms": {k: latency[k] for k in ("p50", "p95", "max", "n")},
        "command_latency_ticks_p95": latency["ticks_p95"],
        "tick_ms_without_monitor": round(base, 5),
        "live_view_ms_per_tick": round(live - base, 5),
        "status_lines_ms_per_tick": round(lines - base, 5),
        "realtime_lateness_ms_with_live_view": lateness,
        "targets": {"command_latency_ticks_p95": 1.0, "live_view_ms_per_tick": 0.1},
    }
    print(json.dumps(doc, indent=2))


if __name__ == "__main__":
    main()
