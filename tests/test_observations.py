"""The observations table: every feature, stop, failed attempt, fault and operator command at its distance."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import pytest
from report_helpers import (
    COURSE_D,
    COURSE_D_FAILING_SEED,
    INSPECTION_ROUTE,
    dry_run,
    events,
)

from airo_mission.engine.session import execute
from airo_mission.engine.steps.bend import BendBehaviour
from airo_mission.engine.steps.return_ import ReturnBehaviour
from airo_mission.engine.steps.straight import StraightBehaviour
from airo_mission.engine.steps.tbranch import RETRYABLE, TBranchBehaviour
from airo_mission.mission.loader import load_mission, load_pipe
from airo_mission.report.inputs import write_observations
from airo_mission.telemetry.causes import AT_JUNCTION, CAUSES, FeatureSpan, failure_cause, lay_out
from airo_mission.telemetry.observations import observation_rows


@pytest.fixture(scope="module")
def route_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return dry_run(tmp_path_factory.mktemp("route") / "run", INSPECTION_ROUTE)


@pytest.fixture(scope="module")
def failing_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return dry_run(tmp_path_factory.mktemp("d") / "run", COURSE_D, "--seed", str(COURSE_D_FAILING_SEED))


def test_every_inspection_stop_at_the_distance_of_its_event(route_run: Path) -> None:
    rows = write_observations(route_run)
    stops = {e["label"]: e["distance_m"] for e in events(route_run) if e["event"] == "inspection_started"}
    assert set(stops) == {"weld 1", "branch line"}
    got = {r.label: r for r in rows if r.kind == "inspection"}
    assert set(got) == set(stops)
    for label, d in stops.items():
        assert round(got[label].distance_m, 2) == round(d, 2)
    assert [got["weld 1"].step, got["branch line"].step] == [1, 7]  # the mission's inspect steps


def test_bend_and_tee_with_their_geometry_and_exit(route_run: Path) -> None:
    rows = observation_rows(load_mission(INSPECTION_ROUTE), events(route_run))
    bends = [r for r in rows if r.kind == "bend"]
    assert len(bends) == 1 and "90°" in bends[0].label and "plane 0°" in bends[0].label
    assert bends[0].distance_m == pytest.approx(0.40, abs=0.01)  # the pipe file's first straight is 0.4 m
    (tee,) = [r for r in rows if r.kind == "tee"]
    assert "exit branch" in tee.label and tee.attempt == 1
    detection = next(e for e in events(route_run) if e["event"] == "detection")
    assert tee.distance_m == detection["distance_m"] and tee.t_s == detection["t_s"]
    assert [r.kind for r in rows][0] == "start" and rows[-1].kind == "end" and rows[-1].label == "run completed"
    assert not [r for r in rows if r.kind == "failed attempt"]


def test_failed_attempts_name_their_cause(failing_run: Path) -> None:
    rows = write_observations(failing_run)
    failed = [r for r in rows if r.kind == "failed attempt"]
    assert [r.attempt for r in failed] == [1, 2]
    assert all(r.cause == AT_JUNCTION and r.label.endswith(AT_JUNCTION) for r in failed)
    assert all("joint_overload" in r.detail and "retry" in r.detail for r in failed)
    (tee,) = [r for r in rows if r.kind == "tee"]
    assert tee.attempt == 3 and "3 attempt(s)" in tee.detail


def test_causes_agree_with_the_simulators_ground_truth() -> None:
    """The simulator knows why each traverse failed; the table, from events only, must not contradict it."""
    loaded = load_mission(COURSE_D)
    words = {"false_trigger": "false trigger", "late": AT_JUNCTION, "traction": AT_JUNCTION}
    compared = 0
    for seed in range(1, 9):
        result = execute(loaded, seed=seed, record=False)
        truth = [words[t["reason"]] for t in result.ground_truth["traverses"] if not t["passed"]]
        ours = [r.cause for r in observation_rows(loaded, result.events) if r.kind == "failed attempt"]
        assert ours == truth, f"seed {seed}"
        compared += len(ours)
    assert compared >= 3  # seeds 2, 4, 5 and 8 fail at least once


def _tee(start_m: float = 1.0) -> FeatureSpan:
    return FeatureSpan(3, "tee", start_m, 0.104, None)


@pytest.mark.parametrize(
    "trigger, detection_m, fail_m, cause",
    [
        ("joint_overload", 0.90, 0.92, "false trigger"),  # 10 cm before the edge
        ("traverse_stalled", 1.10, 1.11, "late trigger"),  # 10 cm past it, beyond the turn window
        ("joint_overload", 1.01, 1.02, AT_JUNCTION),
        ("missed_junction", None, 1.5, "missed junction"),
        ("approach_stalled", None, 1.05, "missed junction"),  # at the far wall, never triggered
        ("approach_stalled", None, 0.50, "traction loss"),  # stuck well before the junction
        ("settle_stalled", 1.01, 1.2, "traction loss"),
        ("my_plugin_failure", None, 0.3, "my plugin failure"),
    ],
)
def test_failure_cause(trigger: str, detection_m: float | None, fail_m: float, cause: str) -> None:
    assert failure_cause(trigger, detection_m, _tee(), 0.104, fail_m) == cause


def test_every_built_in_failure_trigger_has_a_cause() -> None:
    triggers = {t for t, _ in RETRYABLE} | set(TBranchBehaviour.spec.failures)
    for step in (StraightBehaviour, BendBehaviour, ReturnBehaviour):
        triggers |= set(step.spec.failures)
    assert triggers - set(CAUSES) == set()


def test_layout_matches_the_simulator() -> None:
    spans = lay_out(load_pipe("missions/pipes/inspection-route.yaml"))
    assert [s.kind for s in spans] == ["straight", "bend", "straight", "tee", "straight"]
    assert spans[3].start_m == pytest.approx(0.4 + 3.14159265 / 2 * 0.15 + 0.4)
    assert spans[4].start_m == pytest.approx(spans[3].start_m + 0.104)


def _ev(t: float, d: float, name: str, **kw: Any) -> dict[str, Any]:
    return {"t_s": t, "distance_m": d, "event": name, **kw}


def test_operator_commands_and_faults_are_rows() -> None:
    loaded = load_mission(COURSE_D)
    evs = [
        _ev(0.0, 0.0, "run_started", mission="course-D", seed=1),
        _ev(5.0, 0.25, "detector_armed", step=1, attempt=1, params={"threshold_deg": 1.0}),
        _ev(6.0, 0.30, "operator_command", command="hold", source="console", accepted=False,
            reason="not while backing off"),
        _ev(7.0, 0.35, "operator_command", command="retry", source="script", accepted=True, step=1),
        _ev(7.0, 0.35, "retry", step=1, failed_attempt=1, next_attempt=2, backoff_m=0.25, reason="operator retry"),
        _ev(8.0, 0.36, "operator_command", command="note", source="console", accepted=True,
            args={"text": "root intrusion at 11 o'clock"}),
        _ev(9.0, 0.40, "fault", kind="sensor_stuck", state="step1_approach", reason="psi2 repeats 12.0"),
    ]
    rows = observation_rows(loaded, evs)
    ops = [r for r in rows if r.kind == "operator"]
    assert [r.label for r in ops] == ["hold", "retry", "note"]
    assert "refused: not while backing off" in ops[0].detail and "from console" in ops[0].detail
    assert "root intrusion" in ops[2].detail
    (failed,) = [r for r in rows if r.kind == "failed attempt"]
    assert failed.cause == "operator" and failed.attempt == 1 and failed.distance_m == 0.35
    (fault,) = [r for r in rows if r.kind == "fault"]
    assert "sensor_stuck" in fault.label and fault.distance_m == 0.40


def test_written_atomically_in_both_forms(failing_run: Path) -> None:
    rows = write_observations(failing_run)
    with open(failing_run / "observations.csv", newline="") as f:
        table = list(csv.DictReader(f))
    doc = json.loads((failing_run / "observations.json").read_text())
    assert len(table) == len(doc["rows"]) == len(rows)
    assert [r["kind"] for r in table] == [r["kind"] for r in doc["rows"]]
    assert table[1]["cause"] == doc["rows"][1]["cause"] == AT_JUNCTION
    assert not list(failing_run.glob("*.tmp")) and not list(failing_run.glob(".*"))


def test_a_tee_never_passed_is_in_the_table(tmp_path: Path) -> None:
    text = COURSE_D.read_text().replace("threshold_deg: 1.0", "threshold_deg: 5.0")  # never triggers
    assert "threshold_deg: 5.0" in text
    mission = tmp_path / "never.yaml"
    mission.write_text(text)
    result = execute(load_mission(mission), record=False)
    rows = observation_rows(load_mission(mission), result.events)
    (tee,) = [r for r in rows if r.kind == "tee"]
    assert tee.label == "tee, exit branch not taken" and tee.attempt == 5 and "retries exhausted" in tee.detail
    failed = [r for r in rows if r.kind == "failed attempt"]
    assert len(failed) == 5 and {r.cause for r in failed} == {"missed junction"}
    assert rows[-1].label == "run aborted"
