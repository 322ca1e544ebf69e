"""The ROC benchmark's machinery, on a few real simulator streams (the full run is bench/bench_detection.py)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from bench_helpers import load_bench

from airo_mission.detection.moving_average import MovingAverageDetector, MovingAverageParams
from airo_mission.detection.sea_torque import SeaTorqueDetector, SeaTorqueParams
from airo_mission.mission.model import NoiseOptions
from airo_mission.robot.params import robot_profile

bench = load_bench("bench_detection")
ROBOT = robot_profile("airo-5.2")


@pytest.fixture(scope="module")
def streams() -> tuple[dict, list]:
    return bench.streams_for(NoiseOptions(), 6, 10.0, ROBOT, 0)


def test_course_streams_carry_the_true_contact_loss(streams: tuple[dict, list]) -> None:
    courses, straight = streams
    assert sorted(courses) == list("ABCDEFGHIJ")
    for course, sts in courses.items():
        for st in sts:
            assert st.loss_t_s is not None, course
            assert 0.2 <= st.distance_m <= 0.3
            t = [s.t_s for s in st.samples]
            assert t[0] < st.loss_t_s < t[-1] and t == sorted(t)
            # the simulator's deadline: allowed travel / true speed − one tick − the bend lag
            assert math.isfinite(st.deadline_s) and 0.1 < st.deadline_s < 1.5
    assert sum(s.distance_m for s in straight) == pytest.approx(10.0, rel=0.01)


def test_a_lower_threshold_never_triggers_later(streams: tuple[dict, list]) -> None:
    courses, _ = streams
    for sts in courses.values():
        for st in sts:
            lo = bench.first_trigger(MovingAverageDetector(MovingAverageParams(threshold_deg=0.8)), st.samples)
            hi = bench.first_trigger(MovingAverageDetector(MovingAverageParams(threshold_deg=1.0)), st.samples)
            assert lo is not None and (hi is None or lo <= hi)


def test_evaluate_reports_every_course_and_the_false_trigger_rate(streams: tuple[dict, list]) -> None:
    courses, straight = streams
    rows = {
        thr: bench.evaluate(MovingAverageDetector(MovingAverageParams(threshold_deg=thr)), courses, straight)
        for thr in (0.6, 1.0)
    }
    for row in rows.values():
        assert set(row["courses"]) == set("ABCDEFGHIJ")
        for c in row["courses"].values():
            assert 0.0 <= c["detect_rate"] <= 1.0
            assert 0.0 <= c["early_rate"] <= 1.0
        assert 0.0 <= row["false_triggers_per_approach"] <= 1.0
    # 0.6° is below what σ = 0.25° noise allows (PHYSICS.md): it triggers on the straight
    assert rows[0.6]["false_triggers_per_100m"] > rows[1.0]["false_triggers_per_100m"]
    assert rows[0.6]["false_triggers_per_100m"] > 20
    assert rows[0.6]["false_triggers_per_approach"] > rows[1.0]["false_triggers_per_approach"]


def test_sea_torque_beats_the_paper_on_course_d(streams: tuple[dict, list]) -> None:
    courses, straight = streams
    more = {"D": courses["D"] + bench.streams_for(NoiseOptions(), 14, 0.0, ROBOT, 100)[0]["D"]}
    ours = bench.evaluate(SeaTorqueDetector(SeaTorqueParams()), more, straight)
    paper = bench.evaluate(MovingAverageDetector(MovingAverageParams()), more, straight)
    # the sphere leaves the edge Rr/v = 0.65 s after its centre reached it (docs/simulator.md, "Contact
    # release"); the merged bench's detect_rate is already in time by the simulator's deadline (allowed
    # travel, command delay and bend lag: detection/deadline.py), the traverse window physics compared in
    d_ours, d_paper = ours["courses"]["D"], paper["courses"]["D"]
    assert d_ours["detect_rate"] >= d_paper["detect_rate"]
    assert d_ours["latency_s_median"] < d_paper["latency_s_median"]
    assert ours["false_triggers_per_100m"] == 0.0


def test_the_command_prints_one_json_document_and_a_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    png = tmp_path / "roc.png"
    assert bench.main(["--quick", "--trials", "3", "--straight-m", "5", "--no-variants", "--plot", str(png)]) == 0
    doc = json.loads(capsys.readouterr().out)
    names = {d["name"] for d in doc["detectors"]}
    assert {"moving_average", "cusum", "sea_torque"} <= names
    for d in doc["detectors"]:
        assert set(d) >= {"name", "params", "courses", "false_triggers_per_100m", "false_triggers_per_approach"}
        assert set(d["courses"]) == set("ABCDEFGHIJ")
        assert set(d["courses"]["A"]) >= {"detect_rate", "latency_s_median"}
    paper = [d for d in doc["detectors"] if d["name"] == "moving_average"]
    assert {d["params"]["threshold_deg"] for d in paper} == {0.8, 1.0}
    assert set(doc["oracle_bound"]["courses"]) == set("ABCDEFGHIJ")
    assert set(doc["bend_lag_s"]) == set("ABCDEFGHIJ") and all(0 < lag <= 0.5 for lag in doc["bend_lag_s"].values())
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
