"""Resume against a CAN robot that stays where it stopped: the emulator in its own process, across segments.

``airo-mission emulate`` plays the robot on python-can's ``udp_multicast``
bus in one process and keeps running while ``airo-mission run`` is stopped
with SIGINT in another and then resumed with ``--resume``, as an operator
does with the real robot: nothing is re-driven, the robot braked where it
stopped and the resumed step goes on from there by chainage. Each case is
compared with the same route run whole against a fresh emulator: distance,
distance driven and the chainage of every observation within 2 cm, the same
step results and attempts, events and observations in time order, the stop
recorded as an interruption. Skipped (with the reason) where the machine has
no multicast route, as tests/test_can_cross_process.py is.

Each run is real time (~37 s); the cases run side by side, each robot on a
UDP port of its own, so the file takes about as long as one run.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest
from can_helpers import first_line, multicast_works
from child_signals import default_sigint
from test_resume_chainage import (
    CAN_ROUTE,
    ROOT,
    TOLERANCE_M,
    _check_record,
    _driven_m,
    _observations,
    _odometry,
    _steps,
)

pytestmark = pytest.mark.slow

AIRO = [sys.executable, "-m", "airo_mission.cli"]
#: a group and ports of their own per test process. Sockets bound to one UDP port receive every group joined
#: on it (Linux), so each robot and its host get a port of their own, given to python-can as CAN_CONFIG
GROUP = f"239.74.164.{20 + os.getpid() % 200}"
PORT = 44000 + 10 * (os.getpid() % 500)


def _mission(base: Path, name: str, group: str) -> Path:
    """CAN_ROUTE with the robot on ``group``: the same route, steps and seed as the emulated cases."""
    folder = base / name
    folder.mkdir()
    (folder / "pipe.yaml").write_bytes((ROOT / "missions" / "pipes" / "inspection-route.yaml").read_bytes())
    text = CAN_ROUTE.replace("  sim: {seed: 21}", f"  can: {{interface: udp_multicast, channel: {group}}}")
    path = folder / "route.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def _event_seen(run_dir: Path, predicate: Callable[[dict[str, Any]], bool]) -> bool:
    try:
        lines = (run_dir / "events.jsonl").read_text(encoding="utf-8").splitlines()
    except OSError:
        return False
    for line in lines:
        try:
            if predicate(json.loads(line)):
                return True
        except ValueError:
            continue  # a line being written
    return False


def _entered(name: str, step: int, phase: str | None = None) -> Callable[[dict[str, Any]], bool]:
    return lambda e: e.get("event") == name and e.get("step") == step and (phase is None or e.get("phase") == phase)


#: where each case is stopped: the first event that the predicate accepts, then this many seconds. The places
#: tests/test_resume_chainage.py's emulated CAN cases (course A) do not have, and the traverse again: there the
#: robot's joint is mid-trajectory, which only a robot that stayed where it stopped shows without a re-drive
PLACES: dict[str, tuple[Callable[[dict[str, Any]], bool], float]] = {
    "inspect": (_entered("step_entered", 1), 0.5),
    "bend-drive": (_entered("phase_entered", 3, "drive"), 1.0),
    "backoff": (_entered("phase_entered", 5, "backoff"), 2.0),
    "traverse": (_entered("phase_entered", 5, "traverse"), 1.0),
}


#: ``airo-mission emulate --mission FILE --seed 21`` with a 2 s watchdog instead of 0.2 s, so that a host stalled
#: by a loaded test machine does not trip it mid-run. The resumed run's pre-run check may then find the robot still
#: RUNNING (the first segment's host went quiet less than 2 s before): it waits for the watchdog to brake it and
#: clears the WATCHDOG (--clear-faults), which disarms it until the run's first command
ROBOT = """\
import sys
import can
from airo_mission.backends.can.emulator import Emulator
from airo_mission.backends.can.sil import sim_for_mission
from airo_mission.mission.loader import load_mission
loaded = load_mission(sys.argv[1])
bus = can.Bus(interface="udp_multicast", channel=sys.argv[2])  # port: CAN_CONFIG
print("emulating", file=sys.stderr, flush=True)
try:
    Emulator(bus, sim_for_mission(loaded, 21), loaded.robot, watchdog_s=2.0).run(240.0)
finally:
    bus.shutdown()
"""


def _host(mission: Path, run_dir: Path, *, resume: bool, env: dict[str, str]) -> subprocess.Popen[str]:
    where = ["--resume", str(run_dir)] if resume else ["--out", str(run_dir)]
    return subprocess.Popen([*AIRO, "run", str(mission), *where, "--json", "--yes", "--clear-faults"], stdin=subprocess.DEVNULL, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint)


def _finish(proc: subprocess.Popen[str], timeout_s: float = 120.0) -> dict[str, Any]:
    out, err = proc.communicate(timeout=timeout_s)
    try:
        return dict(json.loads(out))
    except ValueError:
        return {"result": f"no summary (exit {proc.returncode})", "reason": err[-2000:]}


def _against_robot(mission: Path, run_dir: Path, place: str | None, port: int) -> tuple[dict[str, Any], ...]:
    """One robot (emulator process) for the whole case: run, [SIGINT at ``place``, resume]; the summaries."""
    env = {**os.environ, "CAN_CONFIG": json.dumps({"port": port})}
    emulator = subprocess.Popen([sys.executable, "-c", ROBOT, str(mission), GROUP], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                preexec_fn=default_sigint)
    try:
        banner = first_line(emulator, timeout_s=60.0)
        if not banner.startswith("emulating"):
            return ({"result": "no emulator", "reason": banner},)
        time.sleep(0.3)
        host = _host(mission, run_dir, resume=False, env=env)
        if place is None:
            return (_finish(host),)
        predicate, after_s = PLACES[place]
        deadline = time.monotonic() + 90.0
        while host.poll() is None and not _event_seen(run_dir, predicate) and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(after_s)
        host.send_signal(signal.SIGINT)
        first = _finish(host)
        time.sleep(0.5)  # the operator looks; the robot holds where it braked
        return first, _finish(_host(mission, run_dir, resume=True, env=env))
    finally:
        emulator.send_signal(signal.SIGINT)
        try:
            emulator.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            emulator.kill()
            emulator.communicate()


@pytest.fixture(scope="module")
def robot_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    why = multicast_works(GROUP, PORT)
    if why is not None:
        pytest.skip(why)
    base = tmp_path_factory.mktemp("robot")
    names = ["whole", *PLACES]
    with ThreadPoolExecutor(max_workers=len(names)) as pool:  # side by side: each robot on its own port
        futures = {name: pool.submit(_against_robot, _mission(base, name, GROUP), base / name / "run",
                                     None if name == "whole" else name, PORT + i) for i, name in enumerate(names)}
        return {"base": base, "runs": {name: f.result() for name, f in futures.items()}}


@pytest.mark.parametrize("place", sorted(PLACES))
def test_a_robot_stopped_anywhere_goes_on_from_where_it_stopped(place: str, robot_runs: dict[str, Any]) -> None:
    base = robot_runs["base"]
    (whole,) = robot_runs["runs"]["whole"]
    assert whole["result"] == "completed", whole["reason"]
    assert _steps(whole)[5][1:3] == ("completed", 2)  # the whole run backed off once too
    first, second = robot_runs["runs"][place]
    run_dir, whole_dir = base / place / "run", base / "whole" / "run"
    assert first["result"] == "interrupted", first["reason"]
    assert second["result"] == "completed", second["reason"]
    assert second["backend"] == "can" and second["segment"] == 1 and second["run_id"] == first["run_id"]
    assert [s[:3] for s in _steps(second)] == [s[:3] for s in _steps(whole)]
    odo = _odometry(run_dir)
    seam = first["ticks"] - 1
    assert abs(odo[seam + 1] - odo[seam]) < 0.01, f"odometry jumps {odo[seam]} -> {odo[seam + 1]} at the seam"
    assert abs(second["distance_m"] - whole["distance_m"]) < TOLERANCE_M
    assert abs(_driven_m(odo) - _driven_m(_odometry(whole_dir))) < TOLERANCE_M
    got, want = _observations(run_dir), _observations(whole_dir)
    assert [o[:3] for o in got] == [o[:3] for o in want]
    for g, w in zip(got, want, strict=True):
        assert abs(g[3] - w[3]) < TOLERANCE_M, (g, w)
    _check_record(run_dir)
