"""The SEA fusion detector: both pots, the torque-residual check, the matched filter, on the real simulator."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from airo_mission.backends.base import Command, Mode
from airo_mission.backends.sim.backend import SimBackend
from airo_mission.detection.base import DetectorSample
from airo_mission.detection.moving_average import MovingAverageDetector, MovingAverageParams
from airo_mission.detection.sea_torque import SeaTorqueDetector, SeaTorqueParams
from airo_mission.engine.session import execute
from airo_mission.mission.loader import load_mission_text, load_pipe
from airo_mission.mission.model import SimOptions
from airo_mission.registry import DETECTORS, Registry
from airo_mission.robot.params import robot_profile
from airo_mission.robot.sensing import tau3_nm
from airo_mission.testing import check_detector

ROBOT = robot_profile("airo-5.2")
RATIO = ROBOT.pot1_gear_ratio / ROBOT.pot2_gear_ratio
PSI1_DEG, PSI2_DEG = -34.46, -46.03
FORWARD = Command(Mode.TORQUE, torque_nm=-1.0, wheel_speed_mps=0.05)


def _synthetic(n: int, seed: int, step2: np.ndarray | None = None, step1: np.ndarray | None = None) -> list[DetectorSample]:
    rng = np.random.default_rng(seed)
    p1 = PSI1_DEG + 0.25 * rng.standard_normal(n)
    p2 = PSI2_DEG + 0.25 * rng.standard_normal(n)
    if step2 is not None:
        p2 += step2
    if step1 is not None:
        p1 += step1
    return [
        DetectorSample(0.05 * j, float(a), float(b), tau3_nm(float(a), float(b), ROBOT), 0.0025 * j)
        for j, (a, b) in enumerate(zip(p1, p2, strict=True))
    ]


def _first(det: SeaTorqueDetector | MovingAverageDetector, samples: list[DetectorSample]) -> float | None:
    det.reset()
    for s in samples:
        if det.update(s) is not None:
            return s.t_s
    return None


def _ramp(n: int, at: int, size_deg: float, rise: int = 4) -> np.ndarray:
    x = np.zeros(n)
    x[at:] = size_deg * np.minimum(1.0, np.arange(1, n - at + 1) / rise)
    return x


def test_params_are_strict_and_the_default_ratio_is_the_gear_ratio() -> None:
    with pytest.raises(ValidationError):
        SeaTorqueParams(threshold_deg=1.0)  # type: ignore[call-arg]
    with pytest.raises(ValidationError):
        SeaTorqueParams(window_samples=0)
    assert SeaTorqueParams().psi1_ratio == pytest.approx(RATIO, abs=0.01)


def test_conformance_kit() -> None:
    check_detector(lambda: SeaTorqueDetector(SeaTorqueParams()))


def test_a_joint_motion_seen_by_both_pots_triggers_within_four_samples() -> None:
    for seed in range(8):
        step = _ramp(160, 120, 1.2)
        t = _first(SeaTorqueDetector(SeaTorqueParams()), _synthetic(160, seed, step, RATIO * step))
        assert t is not None and 6.0 - 1e-9 <= t <= 6.2 + 1e-9, (seed, t)


def test_fusing_psi1_detects_what_psi2_alone_misses() -> None:
    fused = psi2_only = 0
    for seed in range(30):
        step = _ramp(160, 120, 0.8)
        samples = _synthetic(160, 100 + seed, step, RATIO * step)
        for ratio, _ in ((RATIO, 0), (0.0, 1)):
            t = _first(SeaTorqueDetector(SeaTorqueParams(psi1_ratio=ratio)), samples)
            hit = t is not None and 6.0 <= t <= 6.2 + 1e-9
            if ratio:
                fused += hit
            else:
                psi2_only += hit
    assert fused >= psi2_only + 5  # measured 29 against 20 of 30


def test_a_spike_or_step_on_one_pot_alone_is_not_a_junction() -> None:
    spikes = np.zeros(400)
    spikes[60::20] = 3.0  # 3° spikes on ψ2 every second: a torque jump of 0.38 Nm each
    assert _first(SeaTorqueDetector(SeaTorqueParams()), _synthetic(400, 4, spikes)) is None
    assert _first(MovingAverageDetector(MovingAverageParams()), _synthetic(400, 4, spikes)) is not None
    # ψ2 jumps, ψ1 does not: no joint motion the torque loop would follow. Not a
    # junction within 0.2 s (a lasting offset is absorbed by the baseline later on).
    lone = _ramp(200, 120, 2.0, rise=1)
    t_lone = _first(SeaTorqueDetector(SeaTorqueParams()), _synthetic(200, 5, lone))
    assert t_lone is None or t_lone > 6.2 + 1e-9
    t_both = _first(SeaTorqueDetector(SeaTorqueParams()), _synthetic(200, 5, lone, RATIO * lone))
    assert t_both is not None and t_both <= 6.2 + 1e-9


def test_nan_psi1_falls_back_to_psi2() -> None:
    step = _ramp(160, 120, 2.0)
    samples = [
        DetectorSample(s.t_s, math.nan, s.psi2_deg, math.nan, s.odometry_m)
        for s in _synthetic(160, 9, step, RATIO * step)
    ]
    t = _first(SeaTorqueDetector(SeaTorqueParams()), samples)
    assert t is not None and 6.0 <= t <= 6.3


def _course(course: str, seed: int) -> tuple[list[DetectorSample], float]:
    sim = SimBackend(load_pipe(f"courses/{course}"), ROBOT, SimOptions(seed=seed))
    samples = []
    loss = math.inf
    with sim:
        for _ in range(230):
            sim.send(FORWARD)
            f = sim.read()
            if f.t_s >= 5.0:  # armed ~0.25 m before the junction, as in the course missions
                samples.append(DetectorSample(f.t_s, f.psi1_deg, f.psi2_deg, tau3_nm(f.psi1_deg, f.psi2_deg, ROBOT), f.odometry_m))
            cl = sim.ground_truth()["contact_losses"]
            if cl:
                loss = min(loss, float(cl[0]["t_s"]))
    return samples, loss


def test_on_the_simulator_it_finds_the_junction_of_course_d_sooner_than_eq18() -> None:
    ours, paper = [], []
    for seed in range(12):
        samples, loss = _course("D", seed)
        t = _first(SeaTorqueDetector(SeaTorqueParams()), samples)
        assert t is not None and t >= loss, (seed, t, loss)  # never before the contact loss
        # latencies from the loss of support: the sphere leaves the edge Rr/v after its centre reached it
        released = loss + ROBOT.sphere_wheel_radius_m / FORWARD.wheel_speed_mps
        ours.append(t - released)
        tp = _first(MovingAverageDetector(MovingAverageParams()), samples)
        paper.append(tp - released if tp is not None else math.inf)
    assert max(ours) < 0.3
    assert float(np.median(ours)) < float(np.median(paper))
    # with the release over the edge both find all twelve within 0.2 s of the loss of support
    assert sum(x <= 0.2 + 1e-9 for x in ours) >= sum(x <= 0.2 + 1e-9 for x in paper)


def test_no_false_trigger_on_20_m_of_straight_pipe() -> None:
    det = SeaTorqueDetector(SeaTorqueParams())
    sim = SimBackend(None, ROBOT, SimOptions(seed=3))
    triggers = 0
    with sim:
        for k in range(8000):  # 20 m at 0.05 m/s, re-armed every 0.5 m (200 samples)
            if k % 200 == 0:
                det.reset()
            sim.send(FORWARD)
            f = sim.read()
            if det.update(DetectorSample(f.t_s, f.psi1_deg, f.psi2_deg, tau3_nm(f.psi1_deg, f.psi2_deg, ROBOT), f.odometry_m)):
                triggers += 1
                det.reset()
    assert triggers == 0


def test_the_first_tested_samples_are_not_where_false_triggers_gather() -> None:
    """The warm-up (min_samples = 40) ends when the σ estimate can be trusted.

    On the simulator's straight pipe, re-armed every 0.5 m, the statistic
    crosses 3σ about ten times as often in the first 12 tested samples as
    later when testing starts after 20 samples (the baseline and σ rest on a
    dozen samples); from 40 on the early rate is within noise of the rest.
    """
    det = SeaTorqueDetector(SeaTorqueParams())
    assert det.params.min_samples == 40
    sim = SimBackend(None, ROBOT, SimOptions(seed=11))
    start = det.params.min_samples - 1  # the min_samples-th sample is the first tested
    early = later = n_early = n_later = 0
    with sim:
        for k in range(200 * 200):  # 100 m at 0.05 m/s, armed in 0.5 m windows
            if k % 200 == 0:
                det.reset()
            sim.send(FORWARD)
            f = sim.read()
            det.update(DetectorSample(f.t_s, f.psi1_deg, f.psi2_deg, tau3_nm(f.psi1_deg, f.psi2_deg, ROBOT), f.odometry_m))
            i = k % 200
            if i < start:
                assert math.isnan(det.statistic)
                continue
            high = det.statistic > 3.0
            if i < start + 12:
                early, n_early = early + high, n_early + 1
            else:
                later, n_later = later + high, n_later + 1
    assert later > 10  # the comparison has events to stand on
    assert (early / n_early) < 4.0 * (later / n_later)


def test_a_mission_with_sea_torque_dry_runs_and_records_its_detections() -> None:
    text = (Path(__file__).resolve().parent.parent / "missions" / "course-H.yaml").read_text()
    text = text.replace("{moving_average: {threshold_deg: 1.0, min_samples: 10}}", "{sea_torque: {threshold_sigma: 4.0}}")
    assert "sea_torque" in text
    loaded = load_mission_text(text, "course-H-sea.yaml")
    result = execute(loaded, backend_name="sim", seed=2, record=False)
    dets = [d for s in result.summary["steps"] for d in s["detections"]]
    assert dets and {d["detector"] for d in dets} == {"sea_torque"}
    assert Registry(DETECTORS, "detector").get("sea_torque") is SeaTorqueDetector


def test_telemetry_keeps_degrees_and_the_statistic_in_their_own_columns(tmp_path: Path) -> None:
    """``delta_psi2_deg`` is ψ2's change in degrees for every detector; the σ statistic has its own column."""
    text = (Path(__file__).resolve().parent.parent / "missions" / "course-D-sea-torque.yaml").read_text()
    result = execute(load_mission_text(text, "course-D-sea-torque.yaml"), backend_name="sim", out_dir=tmp_path / "run")
    header, *rows = (tmp_path / "run" / "telemetry.csv").read_text().splitlines()
    cols = header.split(",")
    det = next(d for s in result.summary["steps"] for d in s["detections"])
    row = next(r.split(",") for r in rows if abs(float(r.split(",")[0]) - det["t_s"]) < 1e-6)
    assert float(row[cols.index("delta_psi2_deg")]) == pytest.approx(det["delta_psi2_deg"], abs=1e-4)
    assert float(row[cols.index("detector_statistic")]) == pytest.approx(det["statistic"], abs=1e-4)
    assert det["statistic"] > 3.85 and det["delta_psi2_deg"] < 3.0  # σ units, and degrees
