"""Engine benchmark: per-tick engine overhead and dry-run speed on course D.

Prints one JSON document:

- ``tick_overhead_ms`` {median, p99}: time of ``Runner.tick()`` minus the
  backend's own ``read()``/``send()`` time measured in the same tick (so it is
  engine + safety checks + step + recorder). Target: median ≤ 0.1 ms (0.2% of
  the 50 ms period).
- ``dry_run_sim_s_per_wall_s``: simulated seconds per wall second of a whole
  course-D dry-run (engine, recorder writing a run directory, simulator).
  Target ≥ 300.
- ``trigger_ms``: mean cost of one state-machine trigger, for scale.
- ``realtime_tick_overhead_ms``: the same tick overhead in a real-time run
  (wall clock, 50 ms period, course A, ``--realtime-ticks`` ticks per round)
  with ``run.mcap`` written as the session does it in real time (from its
  writer thread), written in blocks on the tick thread (as a dry-run writes
  it: a chunk's rows at once, through the public ``mcap`` Writer), and not
  written at all; the variants alternate in one run, and ``ratio_*`` divide
  by "none". This is the figure that matters on the robot: a dry-run has no
  deadline.
- ``dry_run_mcap_ratio``: wall time of the course-D dry-runs with ``run.mcap``
  over the same dry-runs without it, alternating in this run (what the file
  costs a dry-run).
- ``steps_scaling``: wall time per tick of a dry-run (run directory written)
  of a mission of N straight steps, N = 10, 1,000, 10,000 (``--steps``), and
  the ratio of the largest to the smallest. Target: flat (ratio ≈ 1): the
  cost of a tick must not grow with the number of steps or events.

Usage: ``python bench/bench_engine.py [--repeats N]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from airo_mission.backends.base import Backend, BackendContext, Command, SensorFrame
from airo_mission.engine.clock import SimClock
from airo_mission.engine.plan import make_plan
from airo_mission.engine.session import Session, backend_options, execute
from airo_mission.mission.loader import load_mission
from airo_mission.registry import BACKENDS, Registry

ROOT = Path(__file__).resolve().parent.parent
MISSION = ROOT / "missions" / "course-D.yaml"


class TimedBackend(Backend):
    """Delegates to the real backend and adds up the time spent inside it."""

    def __init__(self, inner: Backend) -> None:
        self.inner = inner
        self.period_s = inner.period_s
        self.simulated_time = inner.simulated_time
        self.spent_s = 0.0

    def open(self) -> None:
        self.inner.open()

    def read(self) -> SensorFrame:
        t = time.perf_counter()
        try:
            return self.inner.read()
        finally:
            self.spent_s += time.perf_counter() - t

    def send(self, command: Command) -> None:
        t = time.perf_counter()
        try:
            self.inner.send(command)
        finally:
            self.spent_s += time.perf_counter() - t

    def safe_stop(self) -> None:
        self.inner.safe_stop()

    def close(self) -> None:
        self.inner.close()

    def ground_truth(self) -> dict[str, Any] | None:
        return self.inner.ground_truth()


def _sim(loaded: Any, seed: int) -> Backend:
    cls = Registry(BACKENDS, "backend").get("sim")
    return cls.from_context(
        BackendContext(loaded.mission, loaded.pipe, loaded.robot, backend_options(loaded, "sim"), seed=seed)
    )


def tick_overheads_ms(loaded: Any, seed: int, run_dir: Path, totals: list[float]) -> list[float]:
    run_dir.mkdir(parents=True, exist_ok=True)
    backend = TimedBackend(_sim(loaded, seed))
    session = Session(loaded, backend=backend, backend_name="sim", out_dir=run_dir, seed=seed, clock=SimClock())
    runner = session.build()
    runner.start()
    out: list[float] = []
    clock = runner.clock
    k = 0
    try:
        while True:
            before = backend.spent_s
            t = time.perf_counter()
            running = runner.tick()
            total = time.perf_counter() - t
            out.append((total - (backend.spent_s - before)) * 1e3)
            totals.append(total * 1e3)
            if not running:
                break
            k += 1
            clock.sleep_until(k * runner.period_s)
    finally:
        runner.close()
        assert session.recorder is not None
        session.recorder.close()
    return out


class _NoMcap:
    """Stands in for the session's McapLog in the "none" variant (bench only)."""

    def __init__(self, *_a: Any, **_k: Any) -> None: ...

    def close(self) -> None: ...


def realtime_tick_overheads_ms(loaded: Any, ticks: int, variant: str, run_dir: Path) -> list[float]:
    """Tick overhead of a wall-clock run for ``ticks`` ticks, run.mcap written per ``variant``."""
    import airo_mission.engine.session as session_module
    from airo_mission.engine.clock import WallClock
    from airo_mission.telemetry.mcap_log import McapLog

    factories: dict[str, Any] = {
        "thread": McapLog,
        "blocks": lambda d, **_k: McapLog(d, threaded=False),
        "none": _NoMcap,
    }
    saved = session_module.McapLog
    session_module.McapLog = factories[variant]  # type: ignore[misc]
    try:
        backend = TimedBackend(_sim(loaded, 3))
        session = Session(loaded, backend=backend, backend_name="sim", out_dir=run_dir, seed=3, clock=WallClock())
        runner = session.build()
    finally:
        session_module.McapLog = saved  # type: ignore[misc]
    runner.start()
    out: list[float] = []
    start = time.monotonic()
    try:
        for k in range(1, ticks + 1):
            before = backend.spent_s
            t = time.perf_counter()
            running = runner.tick()
            out.append((time.perf_counter() - t - (backend.spent_s - before)) * 1e3)
            if not running:
                break
            time.sleep(max(0.0, start + k * runner.period_s - time.monotonic()))
    finally:
        runner.close()
        if session.mcap_log is not None:
            session.mcap_log.close()
        assert session.recorder is not None
        session.recorder.close()
        session.release()
    return out


def _stats(values: list[float]) -> dict[str, float]:
    values = sorted(values)
    return {"median": round(statistics.median(values), 5),
            "p99": round(values[min(len(values) - 1, int(0.99 * len(values)))], 5)}


def trigger_ms(loaded: Any) -> float:
    from airo_mission.engine.compiler import compile_spec
    from airo_mission.engine.machine import build_machine

    plan = make_plan(loaded)
    spec = compile_spec([(k, type(s).spec) for k, s in zip(plan.kinds, plan.steps, strict=True)])

    class Hooks:
        def enter_step(self, i: int, e: Any) -> None: ...
        def exit_step(self, i: int, e: Any) -> None: ...
        def enter_phase(self, i: int, p: str, e: Any) -> None: ...
        def enter_special(self, n: str, e: Any) -> None: ...
        def can_retry(self, e: Any) -> bool:
            return True
        def machine_exception(self, e: Any) -> None: ...

    machine, model = build_machine(spec, Hooks())
    model.trigger("begin")
    model.trigger("done")
    n = 2000
    t = time.perf_counter()
    for _ in range(n // 2):
        model.trigger("missed_junction")
        model.trigger("backed_off")
    return (time.perf_counter() - t) / n * 1e3


def steps_scaling(counts: list[int], root: Path) -> dict[str, Any]:
    """Per-tick wall time of a recorded dry-run of N short straight steps, for each N."""
    from airo_mission.mission.loader import load_mission_text

    out: dict[str, Any] = {}
    for n in counts:
        text = ("version: 1\nname: scale\nsafety: {mission_timeout_s: 86400}\nsteps:\n"
                + "  - straight: {distance_m: 0.02}\n" * n)
        loaded = load_mission_text(text, f"<{n} steps>")
        t = time.perf_counter()
        result = execute(loaded, backend_name="sim", seed=1, out_dir=root / f"steps{n}")
        wall = time.perf_counter() - t
        assert result.summary["result"] == "completed", result.summary["reason"]
        out[str(n)] = {"ticks": result.summary["ticks"], "ms_per_tick": round(wall / result.summary["ticks"] * 1e3, 4)}
    first, last = out[str(counts[0])]["ms_per_tick"], out[str(counts[-1])]["ms_per_tick"]
    out["ratio_largest_to_smallest"] = round(last / first, 3)
    return out


def _dry_run(loaded: Any, seed: int, run_dir: Path, mcap: bool) -> Any:
    """A recorded course-D dry-run, with or without ``run.mcap`` (the session's McapLog swapped out)."""
    import airo_mission.engine.session as session_module

    saved = session_module.McapLog
    if not mcap:
        session_module.McapLog = _NoMcap  # type: ignore[misc,assignment]
    try:
        return execute(loaded, backend_name="sim", seed=seed, out_dir=run_dir)
    finally:
        session_module.McapLog = saved  # type: ignore[misc]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--steps", type=int, nargs="+", default=[10, 1000, 10000], help="mission sizes to scale over")
    ap.add_argument("--realtime-ticks", type=int, default=100, help="ticks per real-time round (0: skip)")
    ap.add_argument("--mcap", choices=["session", "none"], default="session",
                    help="none: the dry-run figures without run.mcap (the engine core's own cost)")
    args = ap.parse_args()
    if args.mcap == "none":
        import airo_mission.engine.session as session_module

        session_module.McapLog = _NoMcap  # type: ignore[misc,assignment]
    loaded = load_mission(MISSION)
    seed = 4
    overheads: list[float] = []
    totals: list[float] = []
    speeds: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeats):
            overheads += tick_overheads_ms(loaded, seed + r, Path(tmp) / f"ticks{r}", totals)
        walls: dict[str, list[float]] = {"mcap": [], "none": []}
        for r in range(args.repeats):
            for variant in ("mcap", "none") if args.mcap == "session" else ("none",):
                t = time.perf_counter()
                result = _dry_run(loaded, seed, Path(tmp) / f"run{r}-{variant}", variant == "mcap")
                wall = time.perf_counter() - t
                walls[variant].append(wall)
                if variant == "mcap" or args.mcap == "none":
                    speeds.append(result.summary["sim_time_s"] / wall)
        scaling = steps_scaling(sorted(args.steps), Path(tmp))
        realtime: dict[str, list[float]] = {"thread": [], "blocks": [], "none": []}
        if args.realtime_ticks > 0:
            a_mission = load_mission(ROOT / "missions" / "course-A.yaml")
            for r in range(args.repeats):
                for variant, got in realtime.items():
                    got += realtime_tick_overheads_ms(a_mission, args.realtime_ticks, variant,
                                                      Path(tmp) / f"rt-{variant}-{r}")
    overheads.sort()
    doc = {
        "mission": "course-D",
        "mcap": args.mcap,
        "ticks": len(overheads),
        "tick_overhead_ms": {
            "median": round(statistics.median(overheads), 5),
            "p99": round(overheads[min(len(overheads) - 1, int(0.99 * len(overheads)))], 5),
        },
        "tick_total_with_sim_ms_median": round(statistics.median(totals), 5),
        "tick_overhead_fraction_of_period": round(statistics.median(overheads) / 50.0, 6),
        "dry_run_sim_s_per_wall_s": round(statistics.median(speeds), 1),
        "dry_run_sim_time_s": result.summary["sim_time_s"],
        "trigger_ms": round(trigger_ms(loaded), 4),
        "steps_scaling": scaling,
        "realtime_tick_overhead_ms": {
            "mcap_" + v if v != "none" else "no_mcap": _stats(got) for v, got in realtime.items() if got
        } | ({
            "ratio_thread_median": round(statistics.median(realtime["thread"]) / statistics.median(realtime["none"]), 3),
            "ratio_blocks_median": round(statistics.median(realtime["blocks"]) / statistics.median(realtime["none"]), 3),
        } if realtime["none"] else {}),
        "dry_run_mcap_ratio": round(statistics.median(walls["mcap"]) / statistics.median(walls["none"]), 3)
        if walls["mcap"] else None,
        "load_average": os.getloadavg(),
        "targets": {"tick_overhead_ms_median": 0.1, "tick_overhead_ms_p99": 1.0, "dry_run_sim_s_per_wall_s": 1200,
                    "ratio_thread_median": 1.1},
    }
    print(json.dumps(doc, indent=2))


if __name__ == "__main__":
    main()
