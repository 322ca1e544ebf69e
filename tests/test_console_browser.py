"""The console in a real browser (headless Chromium, Playwright) over a live emulated CAN run.

Loads the page of ``run --backend can --emulate --console``, sees the step
and the distance change, clicks Hold and sees the robot stop (``/api/state``
and, afterwards, ``telemetry.csv``), clicks Resume and sees the mission
complete; a command without the token is refused. Saves a screenshot of the
held console: into docs/console.png when ``AIRO_DOCS_SCREENSHOT=1`` (how the
docs' picture is made), else beside the test's run, so a test run leaves the
work tree as it was.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import pytest

from airo_mission.telemetry.rows import COLUMNS

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run"]
URL = re.compile(r"airo-mission console: (http://127\.0\.0\.1:\d+/)\?token=(\S+)")
WAIT_MS = 120_000  # a loaded 2-core machine: readiness gets minutes, what is asserted does not change

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian's chromium at /usr/bin/chromium (.ci/run installs it)"),
]


class _Lines:
    """Reads a process's stderr in a thread (status lines must never fill the pipe)."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        self.lines: list[str] = []
        self.thread = threading.Thread(target=self._read, args=(proc,), daemon=True)
        self.thread.start()

    def _read(self, proc: subprocess.Popen[str]) -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            self.lines.append(line)

    def wait_for(self, pattern: re.Pattern[str], timeout_s: float = 120.0) -> re.Match[str]:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for line in list(self.lines):
                m = pattern.search(line)
                if m:
                    return m
            time.sleep(0.05)
        raise AssertionError(f"no {pattern.pattern!r} on stderr: {''.join(self.lines)[-2000:]}")


def _wait(predicate: object, timeout_s: float = 120.0, what: str = "") -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():  # type: ignore[operator]
        assert time.monotonic() < deadline, f"not reached: {what}"
        time.sleep(0.1)


def test_hold_and_resume_from_the_browser_over_an_emulated_can_run(tmp_path: Path) -> None:
    from playwright.sync_api import expect, sync_playwright

    run_dir = tmp_path / "can"
    with sync_playwright() as pw:
        # the browser starts (the heaviest part) before the run, so its start-up cannot starve the run's
        # 50 ms CAN loop on a loaded machine
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        page = browser.new_page(viewport={"width": 1280, "height": 960})
        page.goto("about:blank")
        proc = subprocess.Popen(
            [sys.executable, "-m", "airo_mission.cli", "run", str(ROOT / "missions" / "course-A.yaml"),
             "--backend", "can", "--emulate", "--console", "127.0.0.1:0", "--quiet", "--out", str(run_dir)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
        )
        try:
            lines = _Lines(proc)
            base, token = lines.wait_for(URL).groups()
            api = httpx.Client(base_url=base, timeout=30)
            # without the token the run is visible but nothing can be commanded
            assert api.get("api/state").status_code == 200
            refused = api.post("api/commands", json={"command": "brake"})
            assert refused.status_code == 401
            page.goto(f"{base}?token={token}")
            expect(page.locator("#mission")).to_have_text("course-A", timeout=WAIT_MS)
            assert "token" not in page.url  # taken out of the address bar
            seen_steps, seen_m = set(), []
            deadline = time.monotonic() + 180
            while not ({"0 straight", "1 tbranch"} <= seen_steps or "2 straight" in seen_steps):
                assert time.monotonic() < deadline, f"steps seen: {seen_steps}"
                assert not page.inner_text("#result"), page.inner_text("#result")  # ended early
                seen_steps.add(page.inner_text("#step"))
                seen_m.append(page.inner_text("#distance"))
                page.wait_for_timeout(200)
            assert len(seen_steps - {"idle"}) >= 2 and len(set(seen_m)) >= 3  # the page follows the run
            expect(page.locator("#step")).to_have_text("2 straight", timeout=WAIT_MS)
            hold = page.locator("button[data-command=hold]")
            expect(hold).to_be_enabled(timeout=WAIT_MS)
            assert page.locator("button[data-command=resume]").get_attribute("title") == "not held"
            hold.click()
            expect(page.locator("#held")).to_have_text("HELD", timeout=WAIT_MS)
            assert "accepted" in page.inner_text("#command-message")
            _wait(lambda: abs(api.get("api/state").json()["speed_mps"]) < 0.002, what="the wheels stop")
            d0 = api.get("api/state").json()["distance_m"]
            page.wait_for_timeout(1500)
            held = api.get("api/state").json()
            assert held["held"] and abs(held["distance_m"] - d0) < 0.002  # stopped in the pipe
            expect(page.locator("button[data-command=resume]")).to_be_enabled(timeout=WAIT_MS)
            assert page.locator("button[data-command=hold]").get_attribute("title") == "already held"
            shot = ROOT / "docs" / "console.png" if os.environ.get("AIRO_DOCS_SCREENSHOT") == "1" else tmp_path / "c.png"
            page.screenshot(path=str(shot))
            assert shot.stat().st_size > 10_000  # a page, not a blank
            page.locator("button[data-command=resume]").click()
            expect(page.locator("#result")).to_contain_text("completed", timeout=WAIT_MS)
            proc.wait(timeout=120)
            assert proc.returncode == 0, "".join(lines.lines)[-2000:]
        finally:
            browser.close()
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    events = [json.loads(x) for x in (run_dir / "events.jsonl").read_text().splitlines()]
    ops = [(e["command"], e["source"], e["accepted"]) for e in events if e["event"] == "operator_command"]
    assert ops == [("hold", "console", True), ("resume", "console", True)]
    start = next(e["t_s"] for e in events if e["event"] == "hold_started")
    end = next(e["t_s"] for e in events if e["event"] == "hold_ended")
    assert end - start > 1.5
    i_t, i_v, i_m = COLUMNS.index("t_s"), COLUMNS.index("speed_mps"), COLUMNS.index("odometry_m")
    rows = [r.split(",") for r in (run_dir / "telemetry.csv").read_text().splitlines()[1:]]
    held = [r for r in rows if start + 1.0 <= float(r[i_t]) <= end]
    assert held and all(abs(float(r[i_v])) < 0.002 for r in held)  # telemetry shows the hold
    assert max(float(r[i_m]) for r in held) - min(float(r[i_m]) for r in held) < 0.002
    assert json.loads((run_dir / "summary.json").read_text())["result"] == "completed"
