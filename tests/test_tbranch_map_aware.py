"""The map-aware T-branch: armed only in a window around the mapped junction, slower there, threshold from a budget."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from airo_mission.backends.base import SensorFrame
from airo_mission.detection.base import supports_budget
from airo_mission.detection.budget import (
    BudgetError,
    any_trigger_probability,
    armed_samples,
    gaussian_tail,
    independent_threshold,
    moving_average_sigmas,
    union_threshold_sigma,
)
from airo_mission.detection.cusum import CusumDetector, CusumParams
from airo_mission.detection.moving_average import MovingAverageDetector, MovingAverageParams
from airo_mission.detection.sea_torque import SeaTorqueDetector, SeaTorqueParams
from airo_mission.engine.context import MissionContext, TickContext
from airo_mission.engine.session import execute
from airo_mission.engine.status import Status
from airo_mission.engine.steps.tbranch import TBranchBehaviour
from airo_mission.mission.chainage import odometry_tolerance_m, tee_spans
from airo_mission.mission.loader import LoadedMission, load_mission, load_mission_text
from airo_mission.registry import DETECTORS, Registry
from airo_mission.robot.params import RobotParams

ROOT = Path(__file__).resolve().parent.parent
DT = 0.05
ROBOT = RobotParams()
PSI1, PSI2 = -34.46, -46.03

MISSION = """\
version: 1
name: map-aware
pipe: courses/D
steps:
  - tbranch:
      exit: branch
      detector: {moving_average: {threshold_deg: 5.0, min_samples: 10}}
      arm_window_m: 0.1
      approach_speed_mps: 0.025
      %s
  - straight: {distance_m: 0.3}
"""


def _step(extra: str = "") -> tuple[TBranchBehaviour, LoadedMission]:
    loaded = load_mission_text(MISSION % extra, "<map-aware>")
    ctx = MissionContext(loaded.mission, loaded.robot, loaded.pipe, Registry(DETECTORS, "detector"))
    return TBranchBehaviour(loaded.mission.steps[0].tbranch, 0, ctx), loaded  # type: ignore[union-attr]


def _drive(step: TBranchBehaviour, odometry: list[float]) -> tuple[list[tuple[str, dict[str, Any]]], list[Any], int]:
    """Tick the approach over quiet frames at ``odometry``; (events, commands, index of the last tick).

    Each event's data gets ``tick``: the index of the frame it was emitted on (−1: on entering).
    """
    events: list[tuple[str, dict[str, Any]]] = []
    tick = [-1]
    ctx = TickContext(emit=lambda name, data: events.append((name, {**data, "tick": tick[0]})))
    ctx.t_s, ctx.odometry_m = 0.0, 0.0
    step.enter(ctx)
    step.enter_phase("approach", ctx)
    commands = []
    for k, odo in enumerate(odometry):
        tick[0] = k
        frame = SensorFrame(t_s=DT * (k + 1), seq=k + 1, psi1_deg=PSI1, psi2_deg=PSI2, odometry_m=odo,
                            wheel_speed_mps=0.05, roll_deg=0.0)
        ctx.t_s, ctx.odometry_m = frame.t_s, odo
        status, command = step.update(frame, ctx)
        commands.append(command)
        if status is not Status.RUNNING:
            return events, commands, k
    return events, commands, -1


def test_the_window_arms_and_disarms_at_the_mapped_odometry_and_slows_inside() -> None:
    step, loaded = _step()
    (tee,) = tee_spans(loaded.pipe)  # type: ignore[arg-type]
    half = 0.1 + odometry_tolerance_m(tee.start_m)
    start, end = tee.start_m - half, tee.start_m + half
    odometry = [0.0025 * k for k in range(400)]
    events, commands, last = _drive(step, odometry)
    names = [name for name, _ in events]
    armed = [data for name, data in events if name == "detector_armed"]
    assert len(armed) == 1 and armed[0]["window_start_m"] == pytest.approx(start)
    assert armed[0]["window_end_m"] == pytest.approx(end)
    first_inside = next(k for k, odo in enumerate(odometry) if odo >= start)
    # armed on the first tick inside the window, not one earlier or later: nothing before it reached the detector
    assert armed[0]["tick"] == first_inside and step.detector is not None
    assert step.detector.samples == last - first_inside + 1  # type: ignore[attr-defined]
    # approach speed commanded inside the window only
    assert {c.wheel_speed_mps for c in commands[:first_inside]} == {0.05}
    assert {c.wheel_speed_mps for c in commands[first_inside:]} == {0.025}
    # disarmed and missed on the first tick at the window's end
    assert odometry[last] >= end - 1e-12 > odometry[last - 1]
    assert names[-1] == "detector_disarmed" and step.outcome is not None
    assert step.outcome.event == "missed_junction" and "arming window" in step.outcome.reason


def test_a_retry_widens_the_window_by_the_tolerance_of_the_distance_backed_off() -> None:
    step, loaded = _step()
    (tee,) = tee_spans(loaded.pipe)  # type: ignore[arg-type]
    step._reversed_m = 0.4  # as if two back-offs of 0.2 m had been driven
    events, _, _ = _drive(step, [0.0025 * k for k in range(400)])
    armed = next(data for name, data in events if name == "detector_armed")
    half = 0.1 + odometry_tolerance_m(tee.start_m + 0.8)
    assert armed["window_start_m"] == pytest.approx(tee.start_m - half)


def test_the_budget_sets_the_moving_average_threshold_for_the_window() -> None:
    step, loaded = _step("false_trigger_budget: 0.01")
    events, _, _ = _drive(step, [0.0025 * k for k in range(400)])
    armed = next(data for name, data in events if name == "detector_armed")
    (tee,) = tee_spans(loaded.pipe)  # type: ignore[arg-type]
    n = armed_samples(2 * (0.1 + odometry_tolerance_m(tee.start_m)), 0.025)
    expected = independent_threshold(0.01, moving_average_sigmas(0.25, n, 10))
    assert armed["params"]["threshold_deg"] == pytest.approx(expected)
    assert any_trigger_probability(expected, moving_average_sigmas(0.25, n, 10)) == pytest.approx(0.01, rel=1e-6)


def test_the_moving_average_budget_threshold_gives_the_budget_on_white_noise() -> None:
    """Eq. (18) on 20,000 seeded approaches of white noise: the share with any trigger is the budget."""
    sigma, samples, budget = 0.25, 120, 0.01
    params = MovingAverageDetector.threshold_for_budget(MovingAverageParams(), budget, samples, sigma)
    threshold = params.threshold_deg  # type: ignore[attr-defined]
    rng = np.random.default_rng(17)
    psi = rng.normal(0.0, sigma, size=(20_000, samples))
    j = np.arange(1, samples + 1)
    delta = psi - np.cumsum(psi, axis=1) / j  # eq. (18)
    hit = (delta[:, 9:] > threshold).any(axis=1).mean()
    # binomial sd 0.0007: 4 sd either side; a per-sample level (≈ 0.01 each sample) or one that ignored the
    # number of samples would be far off
    assert abs(hit - budget) < 0.0028, hit
    # the real detector on the first rows agrees with the vectorised eq. (18)
    det = MovingAverageDetector(params)  # type: ignore[arg-type]
    for row in range(200):
        det.reset()
        fired = any(det.update(_sample(k, v)) is not None for k, v in enumerate(psi[row]))
        assert fired == bool((delta[row, 9:] > threshold).any())


def _sample(k: int, psi2: float) -> Any:
    from airo_mission.detection.base import DetectorSample

    return DetectorSample(k * DT, 0.0, float(psi2), 0.0, 0.0)


def test_the_gaussian_pieces() -> None:
    assert gaussian_tail(0.0) == pytest.approx(0.5)
    assert gaussian_tail(1.959964) == pytest.approx(0.025, rel=1e-5)
    assert moving_average_sigmas(1.0, 4, 1) == pytest.approx([0.0, math.sqrt(0.5), math.sqrt(2 / 3), math.sqrt(0.75)])
    assert armed_samples(0.26, 0.025) == 208 and armed_samples(0.1, 0.05) == 40
    # the union bound: tests · Q(z) = budget
    z = union_threshold_sigma(0.01, 400)
    assert 400 * gaussian_tail(z) == pytest.approx(0.01, rel=1e-6)


def test_sea_torque_prices_every_matched_filter_and_cusum_cannot() -> None:
    params = SeaTorqueDetector.threshold_for_budget(SeaTorqueParams(), 0.01, 208, 0.25)
    tests = (208 - 40 + 1) * 4
    assert params.threshold_sigma == pytest.approx(union_threshold_sigma(0.01, tests))  # type: ignore[attr-defined]
    assert supports_budget(MovingAverageDetector) and supports_budget(SeaTorqueDetector)
    assert not supports_budget(CusumDetector)
    with pytest.raises(BudgetError, match="'cusum' cannot set its threshold"):
        CusumDetector.threshold_for_budget(CusumParams(), 0.01, 208, 0.25)
    with pytest.raises(BudgetError, match="probability"):
        independent_threshold(1.5, [0.25])


def test_defaults_leave_the_strategy_off() -> None:
    loaded = load_mission(ROOT / "missions" / "course-D.yaml")
    p = loaded.mission.steps[1].tbranch  # type: ignore[union-attr]
    assert (p.arm_window_m, p.approach_speed_mps, p.false_trigger_budget) == (None, None, None)
    ctx = MissionContext(loaded.mission, loaded.robot, loaded.pipe, Registry(DETECTORS, "detector"))
    step = TBranchBehaviour(p, 1, ctx)
    assert not step.map_aware and step.window_command == step.drive_command


def test_on_the_simulator_the_window_arms_slows_and_detects_course_d() -> None:
    loaded = load_mission(ROOT / "missions" / "course-D-map-aware.yaml")
    (tee,) = tee_spans(loaded.pipe)  # type: ignore[arg-type]
    completed = 0
    for seed in range(4):
        result = execute(loaded, backend_name="sim", seed=seed, record=False)
        completed += result.summary["result"] == "completed"
        armed = [e for e in result.events if e["event"] == "detector_armed"]
        assert armed and all(e["window_start_m"] <= e["distance_m"] < e["window_start_m"] + 0.05 * DT + 1e-9
                             for e in armed[:1])
        header = result.telemetry_lines[0].split(",")
        col_odo, col_state = header.index("odometry_m"), header.index("state")
        col_cmd = header.index("speed_mps")  # the commanded wheel speed
        detections = [e for e in result.events if e["event"] == "detection"]
        for d in detections:
            assert abs(d["distance_m"] - tee.start_m) < odometry_tolerance_m(tee.start_m) + 0.03
        rows = [r.split(",") for r in result.telemetry_lines[1:]]
        inside = [float(r[col_cmd]) for r in rows if "approach" in r[col_state]
                  and float(r[col_odo]) > armed[0]["window_start_m"] + 0.01]
        before = [float(r[col_cmd]) for r in rows if "approach" in r[col_state]
                  and float(r[0]) < armed[0]["t_s"] - 1e-9]  # the first approach, before its window
        assert inside and set(inside) == {0.025} and set(before) == {0.05}
    assert completed >= 3
