"""Failures and faults on the real simulator: exhausted retries, a sensor freeze, determinism."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from mission_templates import COURSE_D

from airo_mission.backends.base import BRAKE, BackendContext, Mode
from airo_mission.engine.session import Session, backend_options, execute
from airo_mission.mission.loader import load_mission
from airo_mission.registry import BACKENDS, Registry
from airo_mission.telemetry.rows import without_run_columns


def _mission(tmp_path: Path, *, name: str = "d", sim: str = "{seed: 4}", threshold: float = 1.0,
             attempts: int = 5, on_abort: str = "stop") -> Path:
    p = tmp_path / f"{name}.yaml"
    p.write_text(
        COURSE_D.format(name=name, sim=sim, threshold=threshold, attempts=attempts, on_abort=on_abort),
        encoding="utf-8",
    )
    return p


def _events(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()]


def test_a_detector_that_never_triggers_exhausts_its_retries(tmp_path: Path) -> None:
    result = execute(load_mission(_mission(tmp_path, threshold=5.0, attempts=4)), out_dir=tmp_path / "run")
    s = result.summary
    assert s["result"] == "aborted" and result.exit_code == 1
    tb = s["steps"][1]
    assert tb["result"] == "aborted" and tb["attempts"] == 4
    assert "retries exhausted after 4" in tb["reason"]
    assert s["steps"][2]["result"] == "not_reached"
    events = _events(tmp_path / "run")
    names = [e["event"] for e in events]
    assert names.count("retry") == 3 and names.count("detector_armed") == 4
    assert "retries_exhausted" in names
    failures = [e for e in events if e["event"] in ("missed_junction", "approach_stalled")]
    assert len(failures) == 4 and all("reason" in e and "distance_m" in e for e in failures)
    assert json.loads((tmp_path / "run" / "summary.json").read_text()) == s


def test_on_abort_return_drives_back_to_the_entry(tmp_path: Path) -> None:
    result = execute(load_mission(_mission(tmp_path, threshold=5.0, attempts=2, on_abort="return")), record=False)
    s = result.summary
    assert s["result"] == "aborted" and s["final_state"] == "aborted"
    assert abs(s["distance_m"]) < 0.01
    assert any(e["event"] == "abort_return_started" for e in result.events)


def test_detector_override_replaces_the_missions_detector(tmp_path: Path) -> None:
    loaded = load_mission(_mission(tmp_path))
    result = execute(loaded, record=False, detector_override={"moving_average": {"threshold_deg": 5.0}})
    assert result.summary["result"] == "aborted"
    armed = [e for e in result.events if e["event"] == "detector_armed"]
    assert all(e["params"]["threshold_deg"] == 5.0 for e in armed)


def test_a_sensor_freeze_faults_brakes_and_keeps_telemetry(tmp_path: Path) -> None:
    loaded = load_mission(_mission(tmp_path, sim="{seed: 4, faults: [{kind: freeze, at_s: 3}]}"))
    backend = Registry(BACKENDS, "backend").get("sim").from_context(
        BackendContext(loaded.mission, loaded.pipe, loaded.robot, backend_options(loaded, "sim"))
    )
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    session = Session(loaded, backend=backend, out_dir=run_dir)
    runner = session.build()
    result = session.run()
    s = result.summary
    assert s["result"] == "faulted" and result.exit_code == 3
    assert s["reason"].startswith("stale_sensor")
    assert runner.last_command == BRAKE and runner.last_command.mode is Mode.BRAKE
    assert backend.firmware.command.mode is Mode.BRAKE  # the simulated firmware got it
    rows = (run_dir / "telemetry.csv").read_text().splitlines()[1:]
    last_t = float(rows[-1].split(",")[0])
    assert 2.9 <= last_t <= 3.0 + 0.2 + 0.1  # up to the fault: freeze at 3 s + sensor_timeout_s
    assert len(rows) == s["ticks"]
    fault = [e for e in _events(run_dir) if e["event"] == "fault"]
    assert len(fault) == 1 and fault[0]["kind"] == "stale_sensor"
    assert json.loads((run_dir / "summary.json").read_text())["result"] == "faulted"


def test_same_mission_and_seed_give_identical_telemetry(tmp_path: Path) -> None:
    loaded = load_mission(_mission(tmp_path))
    a = execute(loaded, seed=7, out_dir=tmp_path / "a")
    b = execute(loaded, seed=7, out_dir=tmp_path / "b")
    c = execute(loaded, seed=8, out_dir=tmp_path / "c")
    ta, tb, tc = (without_run_columns((tmp_path / n / "telemetry.csv").read_text().splitlines(keepends=True))
                  for n in ("a", "b", "c"))
    assert ta == tb  # byte for byte, but for each run's own run_id column
    assert ta != tc
    assert a.summary["run_id"] != b.summary["run_id"]
    assert a.summary["seed"] == 7 and c.summary["seed"] == 8
    assert a.summary["steps"] == b.summary["steps"]


def test_the_mission_timeout_aborts(tmp_path: Path) -> None:
    path = tmp_path / "slow.yaml"
    path.write_text("version: 1\nname: slow\nsteps:\n  - straight: {distance_m: 1.0}\n")
    loaded = load_mission(path)
    # validate refuses a written timeout shorter than the route's planned time (20 s here), so the
    # engine's own timeout is tested on a mission changed after loading, as an application could
    safety = loaded.mission.safety.model_copy(update={"mission_timeout_s": 2.0})
    loaded = dataclasses.replace(loaded, mission=loaded.mission.model_copy(update={"safety": safety}))
    result = execute(loaded, record=False)
    s = result.summary
    assert s["result"] == "aborted" and result.exit_code == 1
    assert "mission_timeout" in s["reason"]
    assert 1.99 < s["sim_time_s"] <= 2.1


def test_threshold_adaptations_apply_per_attempt_but_not_over_an_override(tmp_path: Path) -> None:
    text = _mission(tmp_path, threshold=1.0, attempts=4).read_text().replace(
        "backoff_m: 0.25}", "backoff_m: 0.25, adapt: {threshold_deg: [5.0, 1.0]}}"
    )
    path = tmp_path / "adapt.yaml"
    path.write_text(text)
    loaded = load_mission(path)
    result = execute(loaded, record=False)
    armed = [e["params"]["threshold_deg"] for e in result.events if e["event"] == "detector_armed"]
    assert armed[:2] == [5.0, 1.0] and all(t == 1.0 for t in armed[1:])
    tb = result.summary["steps"][1]
    assert tb["attempts"] >= 2
    assert all(d["attempt"] >= 2 for d in tb["detections"])  # 5 deg never triggers
    over = execute(loaded, record=False, detector_override={"moving_average": {"threshold_deg": 1.5}})
    assert {e["params"]["threshold_deg"] for e in over.events if e["event"] == "detector_armed"} == {1.5}


def test_sigma_threshold_adaptations_apply_per_attempt_to_sea_torque(tmp_path: Path) -> None:
    """``adapt.threshold_sigma`` does for the σ-scaled detectors what ``threshold_deg`` does for eq. (18)."""
    text = _mission(tmp_path, threshold=1.0, attempts=4).read_text()
    text = text.replace("{moving_average: {threshold_deg: 1.0, min_samples: 10}}", "{sea_torque: {}}").replace(
        "backoff_m: 0.25}", "backoff_m: 0.25, adapt: {threshold_sigma: [60.0, 3.5]}}"
    )
    assert "sea_torque" in text and "threshold_sigma: [60.0, 3.5]" in text
    path = tmp_path / "adapt-sigma.yaml"
    path.write_text(text)
    result = execute(load_mission(path), record=False)
    armed = [e["params"]["threshold_sigma"] for e in result.events if e["event"] == "detector_armed"]
    assert armed[:2] == [60.0, 3.5] and all(t == 3.5 for t in armed[1:])
    tb = result.summary["steps"][1]
    assert tb["attempts"] >= 2
    assert all(d["attempt"] >= 2 for d in tb["detections"])  # 60σ never triggers
