"""A stop does not depend on the tick loop (issue 29 item 5): the watchdog beside it.

* A real subprocess (the command line's signal handlers around a run of course
  A) whose detector plugin blocks in ``update`` and swallows every exception:
  SIGTERM → BRAKE sent within 1 s of the signal (the stop bound is 0.5 s; the
  child logs every command with ``time.monotonic()``, the clock both processes
  share), exit 143, summary.json written and equal to ``airo-mission
  summarize``, events balanced. On main 9709898 the child never exits (SIGKILL
  only, no brake, no summary).
* In-process, in real time: a detector call that overruns the tick's deadline
  is abandoned as a ``tick_overrun`` fault; when it returns, the abandoned tick
  sends nothing and records nothing.
* Commands posted while the run ends are all decided and recorded before
  ``run_ended``; one posted after it gets a refused future at once.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from blocking_plugin import BlockingDetector
from child_signals import default_sigint
from lifecycle_helpers import balance_problems

from airo_mission.backends.sim.backend import SimBackend
from airo_mission.engine.clock import WallClock
from airo_mission.engine.session import Session
from airo_mission.mission.loader import load_mission, load_mission_text
from airo_mission.registry import DETECTORS, Registry

ROOT = Path(__file__).resolve().parent.parent
COURSE_A = ROOT / "missions" / "course-A.yaml"




def _events(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "events.jsonl").read_text(encoding="utf-8").splitlines()]


def test_sigterm_brakes_and_writes_the_summary_while_a_plugin_blocks(tmp_path: Path) -> None:
    out = tmp_path / "run"
    child = subprocess.Popen([sys.executable, str(ROOT / "tests" / "blocking_plugin.py"), str(out)],
                             cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             preexec_fn=default_sigint)
    try:
        deadline = time.monotonic() + 120.0  # a loaded machine: wait generously for the child to get there
        while not (tmp_path / "blocked").exists():
            assert child.poll() is None, child.communicate()
            assert time.monotonic() < deadline, "the detector never blocked"
            time.sleep(0.05)
        time.sleep(0.2)  # well inside the blocked call
        sent_at = time.monotonic()
        child.send_signal(signal.SIGTERM)
        _out, err = child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
    assert child.returncode == 143, err
    log = [line.split() for line in (tmp_path / "commands.log").read_text(encoding="utf-8").splitlines()]
    brakes = [float(t) for t, mode in log if mode == "BRAKE" and float(t) >= sent_at]
    assert brakes, f"no BRAKE after the signal: {log[-3:]}"
    assert brakes[0] - sent_at < 1.0, f"BRAKE {brakes[0] - sent_at:.2f} s after SIGTERM"
    assert log[-1][1] == "BRAKE"
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["result"] == "interrupted" and summary["exit_code"] == 143
    assert "sigterm" in summary["reason"]
    events = _events(out)
    assert balance_problems(events) == []
    assert [e["event"] for e in events][-3:] == ["step_ended", "transition", "run_ended"]
    rebuilt = subprocess.run([sys.executable, "-m", "airo_mission.cli", "summarize", str(out), "--json"],
                             cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert rebuilt.returncode == 0, rebuilt.stderr
    again = json.loads(rebuilt.stdout)
    for key in ("result", "reason", "exit_code", "steps", "final_state"):
        assert again[key] == summary[key], key


def _registry(block_s: float) -> Registry:
    cls = type("Overrunning", (BlockingDetector,), {"block_s": block_s, "block_at": 1, "marker": None})
    reg = Registry(DETECTORS, "detector")
    reg.register("blocking", cls)
    return reg


QUICK = """\
version: 1
name: quick-a
robot: airo-5.2
pipe: {pipe}
backend:
  sim: {{seed: 1}}
control: {{torque_nm: -1.0, speed_mps: 0.05}}
safety: {{max_joint_torque_nm: 3.76, sensor_timeout_s: 0.2}}
steps:
  - straight: {{distance_m: 0.01}}
  - tbranch:
      exit: main
      detector: {{moving_average: {{threshold_deg: 1.0, min_samples: 10}}}}
  - straight: {{distance_m: 0.3}}
"""


class _Sent:
    def __init__(self, inner: SimBackend) -> None:
        self.inner = inner
        self.sent: list[str] = []

    def send(self, command: object) -> None:
        self.sent.append(command.mode.name)  # type: ignore[attr-defined]
        self.inner.send(command)  # type: ignore[arg-type]

    def __getattr__(self, name: str) -> object:
        return getattr(self.inner, name)


def test_a_detector_call_overrunning_its_deadline_is_abandoned_as_a_fault(tmp_path: Path) -> None:
    loaded = load_mission_text(QUICK.format(pipe="courses/A"), "quick.yaml", ROOT / "missions")
    backend = _Sent(SimBackend(loaded.pipe, loaded.robot, loaded.mission.backend.options))
    session = Session(loaded, backend=backend, record=False, clock=WallClock(),  # type: ignore[arg-type]
                      detectors=_registry(block_s=2.5), detector_override={"blocking": {}})
    result = session.run()  # returns when the blocked call does; the run was ended before by the watchdog
    assert result.summary["result"] == "faulted", result.summary["reason"]
    assert result.summary["reason"].startswith("tick_overrun"), result.summary["reason"]
    assert result.exit_code == 3
    assert backend.sent[-1] == "BRAKE"  # the abandoned tick, when it came back, sent nothing after the brake
    assert balance_problems(result.events) == []
    assert result.events[-1]["event"] == "run_ended"


def test_commands_in_the_last_moments_are_decided_and_recorded(tmp_path: Path) -> None:
    loaded = load_mission(COURSE_A)
    session = Session(loaded, backend_name="sim", record=False)
    runner = session.build()
    runner.start()
    while runner.model.state != "step1_approach":
        assert runner.tick()
    futures = [session.command("note", {"text": f"n{i}"}) for i in range(3)]
    futures.append(session.command("brake"))  # ends the run inside the tick that takes these
    futures += [session.command("note", {"text": "late"}), session.command("hold")]
    result = session.run()
    decided = [f.result(timeout=5) for f in futures]
    assert [d.accepted for d in decided] == [True, True, True, True, False, False]
    names = [e["event"] for e in result.events]
    commands = [e for e in result.events if e["event"] == "operator_command"]
    assert len(commands) == 6 and names.index("run_ended") == len(names) - 1
    after = session.command("note", {"text": "after the end"}).result(timeout=5)
    assert not after.accepted and "ended" in after.reason
