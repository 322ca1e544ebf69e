"""Console benchmark: tick-to-page latency in a real browser, and what the console and run.mcap cost per tick.

Prints one JSON document:

- ``browser_latency_ms`` {p50, p95, max, n}: wall time from the tick thread
  publishing a row (its ``wall_s`` stamp) to the page having drawn it (the
  page's ``requestAnimationFrame`` callback; ``window.airoLatenciesMs``), in
  headless Chromium over ``dry-run --realtime --console`` of course A.
  Target: p95 ≤ 200 ms.
- ``mcap_ms_per_tick``, ``console_ms_per_tick``, ``foxglove_ms_per_tick`` and
  ``console_plus_mcap_ms_per_tick``: dry-runs of course D with the observer(s)
  against the same dry-run without (no run directory, nothing else
  recorded), per tick, best of ``--repeats``; the console source has one
  subscribed stream, drained by a loop in another thread like uvicorn's.
  ``*_ratio``: the run's wall time with them over without. Target: console
  plus MCAP ≤ 0.2 ms per tick.

Usage: ``python bench/bench_console.py [--repeats N] [--no-browser]``.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from airo_mission.engine.session import Session
from airo_mission.mission.loader import load_mission
from airo_mission.operator.console.live import LiveSource
from airo_mission.telemetry.mcap_log import McapLog

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run"]


class _Drain:
    """An asyncio loop in a thread with one subscriber on the console source, drained as uvicorn would."""

    def __init__(self) -> None:
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_forever, daemon=True)
        self.thread.start()
        self.messages = 0

    def attach(self, source: LiveSource) -> None:
        async def drain() -> None:
            q = source.subscribe()
            while await q.get() is not None:
                self.messages += 1

        self.future = asyncio.run_coroutine_threadsafe(drain(), self.loop)
        time.sleep(0.05)

    def stop(self) -> None:
        self.future.result(timeout=30)  # the run's end closed the stream
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join()


def _run_s(what: set[str], tmp: Path) -> tuple[float, int]:
    loaded = load_mission(ROOT / "missions" / "course-D.yaml")
    session = Session(loaded, backend_name="sim", record=False)
    drain = None
    if "mcap" in what:
        d = Path(tempfile.mkdtemp(dir=tmp))
        session.subscribe(McapLog(d))
    if "console" in what:
        source = LiveSource(session)
        session.subscribe(source)
        drain = _Drain()
        drain.attach(source)
    bridge = None
    if "foxglove" in what:
        from airo_mission.operator.foxglove_bridge import FoxgloveBridge

        bridge = FoxgloveBridge(0)
        session.subscribe(bridge)
    t0 = time.perf_counter()
    result = session.run()
    wall = time.perf_counter() - t0
    if drain is not None:
        drain.stop()
    if bridge is not None:
        bridge.close()
    return wall, int(result.summary["ticks"])


def cost_per_tick(repeats: int) -> dict[str, Any]:
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        configs = {"base": set(), "mcap": {"mcap"}, "console": {"console"}, "foxglove": {"foxglove"},
                   "console_plus_mcap": {"console", "mcap"}}
        best: dict[str, float] = {}
        ticks = 0
        for _ in range(repeats):  # interleaved, so a busy moment hits every configuration alike
            for name, what in configs.items():
                wall, ticks = _run_s(what, Path(tmp))
                best[name] = min(best.get(name, float("inf")), wall)
        for name in configs:
            if name == "base":
                continue
            out[f"{name}_ms_per_tick"] = round(max(0.0, best[name] - best["base"]) / ticks * 1e3, 4)
            out[f"{name}_ratio"] = round(best[name] / best["base"], 3)
        out["baseline_ms_per_tick"] = round(best["base"] / ticks * 1e3, 4)
        out["ticks"] = ticks
    return out


def browser_latency() -> dict[str, Any]:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw, tempfile.TemporaryDirectory() as tmp:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        page = browser.new_page()
        page.goto("about:blank")
        proc = subprocess.Popen(
            [sys.executable, "-m", "airo_mission.cli", "dry-run", str(ROOT / "missions" / "course-A.yaml"),
             "--realtime", "--quiet", "--console", "0", "--out", str(Path(tmp) / "run")],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        )
        try:
            assert proc.stderr is not None
            m = None
            while m is None:
                line = proc.stderr.readline()
                if not line:
                    raise SystemExit("the run ended before its console started")
                m = re.search(r"(http://\S+)", line)
            page.goto(m.group(1))
            page.wait_for_selector("body[data-result=completed]", timeout=300_000)
            samples = page.evaluate("window.airoLatenciesMs")
        finally:
            browser.close()
            proc.wait(timeout=120)
    samples = sorted(float(x) for x in samples)
    q = statistics.quantiles(samples, n=100)
    return {"p50": round(statistics.median(samples), 1), "p95": round(q[94], 1), "max": round(samples[-1], 1),
            "n": len(samples)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--no-browser", action="store_true")
    args = parser.parse_args()
    doc: dict[str, Any] = {"benchmark": "console", "targets": {"browser_latency_ms_p95": 200,
                                                               "console_plus_mcap_ms_per_tick": 0.2}}
    doc.update(cost_per_tick(args.repeats))
    if not args.no_browser:
        doc["browser_latency_ms"] = browser_latency()
    print(json.dumps(doc, indent=2))


if __name__ == "__main__":
    main()
