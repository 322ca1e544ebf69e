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


MAP_MISSION = """\
version: 1
name: console-map
pipe: courses/A
backend:
  can: {interface: virtual}
control: {torque_nm: -1.0, speed_mps: 0.05}
steps:
  - straight: {distance_m: 0.10}
  - inspect: {label: "weld W1", code: "JN", note: "look for a crack", dwell_s: 8}
  - straight: {distance_m: 0.10}
"""


def test_the_page_shows_backend_chainage_next_feature_and_the_inspect_countdown(tmp_path: Path) -> None:
    """Read from the screen: the backend mark, chainage, next feature, inspect label and countdown; buttons
    disabled while the stream is not open; a second tab's command refused until it takes control."""
    from playwright.sync_api import expect, sync_playwright

    mission = tmp_path / "m.yaml"
    mission.write_text(MAP_MISSION, encoding="utf-8")
    run_dir = tmp_path / "run"
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        page = browser.new_page(viewport={"width": 1280, "height": 960})
        other = browser.new_page(viewport={"width": 1280, "height": 960})  # a second console session
        offline = browser.new_page(viewport={"width": 1280, "height": 960})
        offline.route("**/api/events", lambda route: route.abort())  # a page that never gets live
        page.goto("about:blank")
        proc = subprocess.Popen(
            [sys.executable, "-m", "airo_mission.cli", "run", str(mission), "--backend", "can", "--emulate",
             "--console", "127.0.0.1:0", "--quiet", "--out", str(run_dir)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
        )
        try:
            lines = _Lines(proc)
            base, token = lines.wait_for(URL).groups()
            offline.goto(f"{base}?token={token}")
            expect(offline.locator("#mission")).to_have_text("console-map", timeout=WAIT_MS)
            hold_offline = offline.locator("button[data-command=hold]")
            expect(hold_offline).to_be_disabled()
            assert hold_offline.get_attribute("title") == "not live yet: connecting to the run"
            page.goto(f"{base}?token={token}")
            other.goto(f"{base}?token={token}")
            expect(page.locator("#backend")).to_have_text("EMULATED", timeout=WAIT_MS)
            expect(page.locator("#next-feature")).to_contain_text("next: segment 1 tee (entry branch → exit main) in",
                                                                   timeout=WAIT_MS)
            expect(page.locator("#chainage")).to_have_text(re.compile(r"^0\.\d{3} m$"), timeout=WAIT_MS)
            expect(page.locator("#inspect-label")).to_have_text("weld W1", timeout=WAIT_MS)
            assert page.inner_text("#inspect-code") == "[JN]" and page.inner_text("#inspect-note") == "look for a crack"
            first = float(page.inner_text("#inspect-countdown").split(" s")[0])
            page.wait_for_timeout(1500)
            later = float(page.inner_text("#inspect-countdown").split(" s")[0])
            assert later < first - 0.5 and "of 8 s" in page.inner_text("#inspect-countdown")
            chainage = float(page.inner_text("#chainage").split(" m")[0])
            ahead = float(page.inner_text("#next-feature").split(" in ")[1].split(" m")[0])
            assert chainage + ahead == pytest.approx(0.50, abs=0.011)  # the tee of course A is 0.50 m in
            # one commander: this page takes control with Hold; the other tab sees it and is refused
            page.locator("button[data-command=hold]").click()
            expect(page.locator("#control-holder")).to_have_text("you", timeout=WAIT_MS)
            expect(other.locator("#control-holder")).to_have_text(re.compile(r"^console [0-9a-f]{12}$"), timeout=WAIT_MS)
            resume_other = other.locator("button[data-command=resume]")
            expect(resume_other).to_be_disabled(timeout=WAIT_MS)
            assert "take control first" in (resume_other.get_attribute("title") or "")
            other.locator("#take-control").click()
            expect(other.locator("#control-holder")).to_have_text("you", timeout=WAIT_MS)
            expect(resume_other).to_be_enabled(timeout=WAIT_MS)
            resume_other.click()
            expect(other.locator("#result")).to_contain_text("completed", timeout=WAIT_MS)
            proc.wait(timeout=120)
            assert proc.returncode == 0, "".join(lines.lines)[-2000:]
        finally:
            browser.close()
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    events = [json.loads(x) for x in (run_dir / "events.jsonl").read_text().splitlines()]
    changes = [e["by"] for e in events if e["event"] == "control_changed"]
    assert changes == ["first command", "hand-over"]
