"""Resume by chainage: a run stopped anywhere goes on with what remains of its step, from where the robot is.

Each case stops a run at one place (mid-straight, inspect, bend roll and
drive, T-branch approach, traverse, settle, back-off, return), resumes it, and
compares the whole record with the same mission run without a stop: the
distance driven and the chainage of every observation agree within 2 cm, the
step results and attempts are the same, time and odometry never jump back.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from airo_mission.engine.checkpoint import ResumeError
from airo_mission.engine.session import execute
from airo_mission.engine.signals import StopRequest
from airo_mission.mission.loader import load_mission

ROOT = Path(__file__).resolve().parent.parent
ROUTE = ROOT / "missions" / "inspection-route.yaml"
TOLERANCE_M = 0.02

# course D with a detector that never triggers: every attempt misses and backs off, the budget runs out
NEVER_TRIGGERS = """\
version: 1
name: d-never
pipe: courses/D
backend:
  sim: {seed: 4}
steps:
  - straight: {distance_m: 0.25}
  - tbranch:
      exit: branch
      trajectory: {alpha_deg: 35, beta_deg: 15, omega_rad_s: 1.6}
      detector: {moving_average: {threshold_deg: 5.0, min_samples: 10}}
      retry: {attempts: 2, backoff_m: 0.25}
  - straight: {distance_m: 0.3}
"""


class StopAfter(StopRequest):
    """A Ctrl-C ``delay`` ticks after the first event that ``predicate`` accepts (an observer of the run)."""

    def __init__(self, predicate: Callable[[dict[str, Any]], bool], delay: int) -> None:
        super().__init__()
        self.predicate, self.delay = predicate, delay
        self.seen: int | None = None
        self.rows = 0

    def event(self, record: dict[str, Any]) -> None:
        if self.seen is None and self.predicate(record):
            self.seen = self.rows

    def row(self, row: Any) -> None:
        self.rows += 1
        if self.seen is not None and self.rows >= self.seen + self.delay and self.signum is None:
            self.signum = 2


def entered(name: str, step: int, phase: str | None = None) -> Callable[[dict[str, Any]], bool]:
    def predicate(e: dict[str, Any]) -> bool:
        return e.get("event") == name and e.get("step") == step and (phase is None or e.get("phase") == phase)

    return predicate


def _odometry(run_dir: Path) -> list[float]:
    with open(run_dir / "telemetry.csv", newline="") as f:
        return [float(r["odometry_m"]) for r in csv.DictReader(f)]


def _times(run_dir: Path) -> list[float]:
    with open(run_dir / "telemetry.csv", newline="") as f:
        return [float(r["t_s"]) for r in csv.DictReader(f)]


def _driven_m(odometry: list[float]) -> float:
    return sum(abs(b - a) for a, b in zip(odometry, odometry[1:], strict=False))


def _observations(run_dir: Path) -> list[tuple[str, str, str, float]]:
    with open(run_dir / "observations.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return [(r["kind"], r["label"], r["step"], float(r["distance_m"])) for r in rows
            if r["kind"] in ("inspection", "bend", "tee", "detection")]


def _steps(summary: dict[str, Any]) -> list[tuple[str, str, int, int]]:
    return [(s["kind"], s["result"], s["attempts"], len(s["detections"])) for s in summary["steps"]]


@pytest.fixture(scope="module")
def whole_route(tmp_path_factory: pytest.TempPathFactory) -> Path:
    run_dir = tmp_path_factory.mktemp("whole") / "run"
    assert execute(load_mission(ROUTE), out_dir=run_dir).exit_code == 0
    return run_dir


def _stopped_then_resumed(mission: Path, run_dir: Path, stop: StopAfter) -> tuple[dict[str, Any], dict[str, Any]]:
    first = execute(load_mission(mission), out_dir=run_dir, stop=stop, observers=[stop])
    assert first.summary["result"] == "interrupted", first.summary["reason"]
    second = execute(load_mission(mission), resume=run_dir)
    return first.summary, second.summary


PLACES = {
    "mid-straight": (entered("step_entered", 0), 40),  # 2.0 s into 5 s
    "inspect": (entered("step_entered", 1), 15),
    "bend-drive": (entered("phase_entered", 3, "drive"), 20),
    "approach": (entered("phase_entered", 5, "approach"), 30),
    "traverse": (entered("phase_entered", 5, "traverse"), 12),
    "settle": (entered("phase_entered", 5, "settle"), 4),
    "return": (entered("step_entered", 8), 200),
}


@pytest.mark.parametrize("place", sorted(PLACES))
def test_a_run_stopped_anywhere_goes_on_from_where_it_stopped(place: str, whole_route: Path, tmp_path: Path) -> None:
    predicate, delay = PLACES[place]
    stop = StopAfter(predicate, delay)
    run_dir = tmp_path / "run"
    first, second = _stopped_then_resumed(ROUTE, run_dir, stop)
    whole = json.loads((whole_route / "summary.json").read_text())
    assert second["result"] == "completed", second["reason"]
    assert _steps(second) == _steps(whole)
    assert len(second["resumes"]) == 1 and second["segment"] == 1 and second["run_id"] == first["run_id"]
    # the robot is where it stopped: odometry and time go on across the seam, no jump back
    odo, times = _odometry(run_dir), _times(run_dir)
    assert all(b > a for a, b in zip(times, times[1:], strict=False)), "time runs back"
    seam = next(i for i, (a, b) in enumerate(zip(odo, odo[1:], strict=False)) if i >= stop.rows - 2)
    assert abs(odo[seam + 1] - odo[seam]) < 0.005, f"odometry jumps {odo[seam]} -> {odo[seam + 1]} at the seam"
    # the same path: net distance, the chainage of every observation, and (but for a back-off) distance driven
    assert abs(second["distance_m"] - whole["distance_m"]) < TOLERANCE_M
    got, want = _observations(run_dir), _observations(whole_route)
    assert [o[:3] for o in got] == [o[:3] for o in want]
    for g, w in zip(got, want, strict=True):
        assert abs(g[3] - w[3]) < TOLERANCE_M, (g, w)
    assert abs(_driven_m(odo) - _driven_m(_odometry(whole_route))) < TOLERANCE_M
    events = [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()]
    assert {e["run_id"] for e in events} == {first["run_id"]}
    assert [e["segment"] for e in events] == sorted(e["segment"] for e in events)
    t = [e["t_s"] for e in events]
    assert all(b >= a for a, b in zip(t, t[1:], strict=False)), "event time runs back"
    _check_record(run_dir)


def test_a_run_stopped_twice_in_one_step_adds_both_parts(whole_route: Path, tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    first = execute(load_mission(ROUTE), out_dir=run_dir, stop=(s := StopAfter(entered("step_entered", 0), 30)),
                    observers=[s])
    assert first.summary["result"] == "interrupted"
    again = StopAfter(lambda e: e.get("event") == "resumed", 30)
    second = execute(load_mission(ROUTE), resume=run_dir, stop=again, observers=[again])
    assert second.summary["result"] == "interrupted"
    third = execute(load_mission(ROUTE), resume=run_dir).summary
    whole = json.loads((whole_route / "summary.json").read_text())
    assert third["result"] == "completed" and third["segment"] == 2 and len(third["resumes"]) == 2
    assert _steps(third) == _steps(whole)
    odo = _odometry(run_dir)
    assert abs(_driven_m(odo) - _driven_m(_odometry(whole_route))) < TOLERANCE_M
    for g, w in zip(_observations(run_dir), _observations(whole_route), strict=True):
        assert g[:3] == w[:3] and abs(g[3] - w[3]) < TOLERANCE_M, (g, w)


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "mission.yaml"
    path.write_text(text)
    return path


def test_a_stop_in_a_back_off_neither_refills_the_budget_nor_drives_it_again(tmp_path: Path) -> None:
    mission = _write(tmp_path, NEVER_TRIGGERS)
    whole = execute(load_mission(mission), out_dir=tmp_path / "whole")
    assert whole.summary["steps"][1]["attempts"] == 2 and whole.summary["result"] == "aborted"
    with pytest.raises(ResumeError, match=r"ended aborted .*retries exhausted.*beyond the retry budget"):
        execute(load_mission(mission), resume=tmp_path / "whole")  # its budget is used: nothing to go on with
    stop = StopAfter(entered("phase_entered", 1, "backoff"), 10)
    run_dir = tmp_path / "run"
    first, second = _stopped_then_resumed(mission, run_dir, stop)
    cp_reasons = [e["reason"] for e in map(json.loads, (run_dir / "events.jsonl").read_text().splitlines())
                  if e["event"] == "checkpoint"]
    assert "backoff" in cp_reasons  # written before the back-off moved
    events = [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()]
    started = [e["attempt"] for e in events if e["event"] == "attempt_started" and e["step"] == 1]
    assert started == [1, 2], started  # attempt 1 is not started again, no third attempt
    assert second["steps"][1]["attempts"] == 2 == whole.summary["steps"][1]["attempts"]
    assert second["result"] == "aborted" and _steps(second) == _steps(whole.summary)
    assert abs(_driven_m(_odometry(run_dir)) - _driven_m(_odometry(tmp_path / "whole"))) < TOLERANCE_M
    for g, w in zip(_observations(run_dir), _observations(tmp_path / "whole"), strict=True):
        assert g[:3] == w[:3] and abs(g[3] - w[3]) < TOLERANCE_M, (g, w)
    _check_record(run_dir)


# ------------------------------------------------------------------ the same over CAN, against the emulator

#: One route with every kind of place, short enough for real time (~37 s): a straight, an inspection stop, a bend,
#: and a T-branch whose first attempt cannot trigger (threshold 60°) so it backs off and takes the tee on its second
CAN_ROUTE = """\
version: 1
name: can-route
pipe: pipe.yaml
backend:
  sim: {seed: 21}
control: {torque_nm: -1.0, speed_mps: 0.08}
safety: {max_joint_torque_nm: 3.76, sensor_timeout_s: 0.2}
steps:
  - straight: {distance_m: 0.2}
  - inspect: {label: "weld 1", dwell_s: 1}
  - straight: {distance_m: 0.2}
  - bend: {angle_deg: 90, plane_deg: 0}
  - straight: {distance_m: 0.33}
  - tbranch:
      exit: branch
      trajectory: {alpha_deg: 35, beta_deg: 15, omega_rad_s: 1.6}
      detector: {moving_average: {threshold_deg: 1.0, min_samples: 10}}
      search_m: 0.1
      speed_mps: 0.05
      retry: {attempts: 2, backoff_m: 0.1, adapt: {threshold_deg: [60.0, 1.0]}}
"""
COURSE_A_SHORT = (ROOT / "missions" / "course-A.yaml").read_text(encoding="utf-8").replace(
    "{distance_m: 0.3}", "{distance_m: 0.05}"
)
CAN_PLACES = {
    "mid-straight": (entered("step_entered", 0), 50),
    "approach": (entered("phase_entered", 1, "approach"), 30),
    "settle": (entered("phase_entered", 1, "settle"), 3),
}


def _emulated(mission: Path, run_dir: Path, *, resume: bool, stop: StopAfter | None = None) -> dict[str, Any]:
    """One segment of ``run --backend can --emulate`` (real time, python-can's virtual bus), as run.py builds it."""
    from airo_mission.backends.can.sil import sil_backend
    from airo_mission.commands.run import EMULATED_CAN, emulated_can_backend
    from airo_mission.engine.session import backend_options

    loaded = load_mission(mission)
    seed = int(backend_options(loaded, "sim").seed)
    if resume:
        backend = emulated_can_backend(loaded, run_dir, resume=run_dir)
        result = execute(loaded, backend=backend, resume=run_dir, seed=seed, backend_label=EMULATED_CAN)
    else:
        backend = sil_backend(loaded, run_dir=run_dir)
        stops = {"stop": stop, "observers": [stop]} if stop is not None else {}
        result = execute(loaded, backend=backend, out_dir=run_dir, seed=seed, backend_label=EMULATED_CAN, **stops)
    return result.summary


def _check_record(run_dir: Path) -> None:
    """Events and observations in time order, one run; the stop recorded as an interruption, not a fault."""
    events = [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()]
    t = [e["t_s"] for e in events]
    assert all(b >= a for a, b in zip(t, t[1:], strict=False)), "event time runs back"
    assert len({e["run_id"] for e in events}) == 1
    assert [e["segment"] for e in events] == sorted(e["segment"] for e in events)
    names = [e["event"] for e in events]
    assert names.count("interrupted") == 1 and "fault" not in names and names.count("resumed") == 1
    with open(run_dir / "observations.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    times = [float(r["t_s"]) for r in rows]
    assert times == sorted(times), "observations out of time order"
    kinds = [r["kind"] for r in rows]
    assert kinds.count("end") == 1 and kinds[-1] == "end" and kinds.count("resume") == 1
    assert [r["label"] for r in rows if r["kind"] == "stop"] == ["interrupted: sigint"]
    assert "fault" not in kinds


@pytest.fixture(scope="module")
def whole_can(tmp_path_factory: pytest.TempPathFactory) -> Path:
    base = tmp_path_factory.mktemp("can")
    mission = base / "a.yaml"
    mission.write_text(COURSE_A_SHORT, encoding="utf-8")
    assert _emulated(mission, base / "run", resume=False)["result"] == "completed"
    return base


@pytest.mark.parametrize("place", sorted(CAN_PLACES))
def test_over_can_a_stopped_run_goes_on_from_where_it_stopped(place: str, whole_can: Path, tmp_path: Path) -> None:
    """~15 s of real time per case: the emulated robot is where the run stopped, not back at the checkpoint."""
    mission, whole_dir = whole_can / "a.yaml", whole_can / "run"
    predicate, delay = CAN_PLACES[place]
    stop = StopAfter(predicate, delay)
    run_dir = tmp_path / "run"
    first = _emulated(mission, run_dir, resume=False, stop=stop)
    assert first["result"] == "interrupted", first["reason"]
    second = _emulated(mission, run_dir, resume=True)
    whole = json.loads((whole_dir / "summary.json").read_text())
    assert second["result"] == "completed", second["reason"]
    assert second["backend"] == "can-emulated" and second["segment"] == 1 and second["run_id"] == first["run_id"]
    assert [s[:3] for s in _steps(second)] == [s[:3] for s in _steps(whole)]
    odo = _odometry(run_dir)
    seam = stop.rows - 1
    assert abs(odo[seam + 1] - odo[seam]) < 0.01, f"odometry jumps {odo[seam]} -> {odo[seam + 1]} at the seam"
    assert abs(second["distance_m"] - whole["distance_m"]) < TOLERANCE_M
    assert abs(_driven_m(odo) - _driven_m(_odometry(whole_dir))) < TOLERANCE_M
    got, want = _observations(run_dir), _observations(whole_dir)
    assert [o[:3] for o in got] == [o[:3] for o in want]
    for g, w in zip(got, want, strict=True):
        assert abs(g[3] - w[3]) < TOLERANCE_M, (g, w)
    _check_record(run_dir)
    assert (run_dir / "frames.part1.blf").is_file() and (run_dir / "frames.blf").is_file()


def _route_traverse(base: Path) -> tuple[dict[str, Any], dict[str, Any], int]:
    stop = StopAfter(entered("phase_entered", 5, "traverse"), 20)  # 1 s into attempt 2's trajectory
    first = _emulated(base / "route.yaml", base / "run", resume=False, stop=stop)
    return first, _emulated(base / "route.yaml", base / "run", resume=True), stop.rows


def test_over_can_a_traverse_after_a_retry_resumes_on_its_trajectory(tmp_path: Path) -> None:
    """The emulator's simulator is re-driven to the stop in its node (engine/catch_up.py, by_progress).

    After a missed window, a back-off and a detection, the lockstep re-drive's decisions are ticks off the
    real-time run's; re-driven by tick count the joint was 12° ahead of the trajectory and the resumed
    traverse faulted (over_torque 10.7 Nm). ~110 s of real time: the whole route, then the stopped one.
    One after the other: two real-time robots and hosts in one process (threads sharing the GIL) once
    starved a JointState frame past the 0.2 s sensor timeout on a 2-core machine (a correct fault).
    """
    (tmp_path / "route.yaml").write_text(CAN_ROUTE, encoding="utf-8")
    (tmp_path / "pipe.yaml").write_bytes((ROOT / "missions" / "pipes" / "inspection-route.yaml").read_bytes())
    whole = _emulated(tmp_path / "route.yaml", tmp_path / "whole", resume=False)
    first, second, stopped_rows = _route_traverse(tmp_path)
    assert whole["result"] == "completed" and _steps(whole)[5][1:3] == ("completed", 2), whole["reason"]
    assert first["result"] == "interrupted", first["reason"]
    assert second["result"] == "completed", second["reason"]
    assert [s[:3] for s in _steps(second)] == [s[:3] for s in _steps(whole)]
    run_dir = tmp_path / "run"
    odo = _odometry(run_dir)
    assert abs(odo[stopped_rows] - odo[stopped_rows - 1]) < 0.01
    assert abs(second["distance_m"] - whole["distance_m"]) < TOLERANCE_M
    assert abs(_driven_m(odo) - _driven_m(_odometry(tmp_path / "whole"))) < TOLERANCE_M
    for g, w in zip(_observations(run_dir), _observations(tmp_path / "whole"), strict=True):
        assert g[:3] == w[:3] and abs(g[3] - w[3]) < TOLERANCE_M, (g, w)
    _check_record(run_dir)
