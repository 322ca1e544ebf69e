"""Wheel slip: the true travel differs from odometry per drive, so T-branch retries differ physically."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from sim_helpers import BACK, FORWARD, backend, drive

from airo_mission.backends.base import BRAKE
from airo_mission.backends.sim.slip import REVERSE_SLIP_FACTOR, SLIP_CLIP_SIGMAS, WheelSlip
from airo_mission.engine.session import execute
from airo_mission.mission.loader import LoadedMission, load_mission
from airo_mission.mission.model import NoiseOptions, SimOptions

MISSIONS = Path(__file__).resolve().parent.parent / "missions"
# odometry noise off so odometry is the pure encoder count; the slip at its default
SLIPPY = NoiseOptions(psi1_sigma_deg=0.0, psi2_sigma_deg=0.0, odometry_sigma_m_per_m=0.0)


def test_a_new_slip_only_when_the_commanded_speed_changes() -> None:
    slip = WheelSlip(0.01, np.random.default_rng(5))
    e1 = slip.fraction_for(0.0, 0.05)
    assert e1 != 0.0
    assert slip.fraction_for(0.05, 0.05) == e1
    assert slip.fraction_for(0.10, 0.0) == e1  # a stop keeps the drive's slip
    assert slip.fraction_for(0.15, 0.05) == e1
    e2 = slip.fraction_for(0.20, -0.05)
    e3 = slip.fraction_for(0.30, 0.05)
    assert len({e1, e2, e3}) == 3
    assert [d["speed_mps"] for d in slip.drives] == [0.05, -0.05, 0.05]
    off = WheelSlip(0.0, np.random.default_rng(5))
    assert off.fraction_for(0.0, 0.05) == 0.0 and off.drives == []


def test_slip_magnitude_forward_and_reverse() -> None:
    slip = WheelSlip(0.01, np.random.default_rng(11))
    fwd, rev = [], []
    for k in range(400):
        fwd.append(slip.fraction_for(2 * k, 0.05))
        rev.append(slip.fraction_for(2 * k + 1, -0.05))
    fwd_a, rev_a = np.array(fwd), np.array(rev)
    assert np.std(fwd_a) == pytest.approx(0.01, rel=0.15)
    assert np.std(rev_a) == pytest.approx(0.01 * REVERSE_SLIP_FACTOR, rel=0.15)
    assert abs(np.mean(fwd_a)) < 0.002
    assert np.max(np.abs(rev_a)) <= SLIP_CLIP_SIGMAS * 0.01 * REVERSE_SLIP_FACTOR + 1e-12


def test_true_travel_is_odometry_times_one_plus_slip() -> None:
    b = backend(None, seed=3, noise=SLIPPY)
    start = b.plant.head_m
    f = drive(b, FORWARD, 40)[-1]
    assert f.odometry_m == pytest.approx(40 * 0.05 * 0.05, abs=1e-12)  # the encoders count the command
    eps_f = b.ground_truth()["wheel_slip"][0]["slip_fraction"]
    assert b.ground_truth()["position_m"] - start == pytest.approx(f.odometry_m * (1 + eps_f), abs=1e-12)
    drive(b, BRAKE, 3)
    mid = b.ground_truth()["position_m"]
    g = drive(b, BACK, 20)[-1]
    drives = b.ground_truth()["wheel_slip"]
    assert len(drives) == 2 and drives[1]["speed_mps"] < 0
    eps_r = drives[1]["slip_fraction"]
    assert eps_r != eps_f
    assert mid - b.ground_truth()["position_m"] == pytest.approx((f.odometry_m - g.odometry_m) * (1 + eps_r), abs=1e-12)
    # a back-off of 1 m by odometry does not bring the head back where it started
    assert b.ground_truth()["position_m"] - start != pytest.approx(g.odometry_m, abs=1e-6)


def test_slip_is_deterministic_per_seed() -> None:
    def run(seed: int) -> tuple[list, list]:
        b = backend("D", seed=seed, noise=NoiseOptions())
        frames = drive(b, FORWARD, 30) + drive(b, BACK, 10) + drive(b, FORWARD, 20)
        return [(f.psi2_deg, f.odometry_m) for f in frames], b.ground_truth()["wheel_slip"]

    assert run(8) == run(8)
    assert run(8)[1] != run(9)[1]


def _course_d_with_freeze(wheel_slip_sigma: float | None = None) -> LoadedMission:
    """Course D with the stale-sensor fault the reliability tests found (a late first attempt)."""
    loaded = load_mission(MISSIONS / "course-D.yaml")
    opts: dict = {"faults": [{"kind": "freeze", "at_s": 2.0, "duration_s": 0.1}]}
    if wheel_slip_sigma is not None:
        # the surface friction spread off too: this is the slip-free reference, every attempt alike
        opts["noise"] = {"wheel_slip_sigma": wheel_slip_sigma, "wall_friction_sigma_ln": 0.0}
    spec = loaded.mission.backend.model_copy(update={"sim": SimOptions.model_validate(opts)})
    return dataclasses.replace(loaded, mission=loaded.mission.model_copy(update={"backend": spec}))


def _retried(loaded: LoadedMission, seeds: range) -> list[list[dict]]:
    """The traverses of every run whose first attempt failed."""
    out = []
    for seed in seeds:
        traverses = execute(loaded, backend_name="sim", seed=seed, record=False).ground_truth["traverses"]
        if traverses and not traverses[0]["passed"]:
            out.append(traverses)
    return out


TICK_TRAVEL_M = 0.05 * 0.05
"""Head travel per 50 ms tick at the course speed."""


def _tick_phases_m(traverses: list[dict]) -> list[float]:
    """Where within a tick's travel each attempt's switch came (distance past the loss mod one tick)."""
    return [t["switch_distance_past_loss_m"] % TICK_TRAVEL_M for t in traverses if t["switch_distance_past_loss_m"] is not None]


def test_without_slip_a_retry_repeats_the_failed_attempt() -> None:
    """The reason for the slip model: backing off by odometry returns to the same true spot.

    Every retry then meets the edge at the same phase of the 50 ms ticks: the
    switch distances differ by whole ticks at most, and some runs repeat the
    failed attempt ('late' again on the retry).
    """
    retried = [t for t in _retried(_course_d_with_freeze(0.0), range(6)) if len(t) >= 2]
    assert retried
    for traverses in retried:
        phases = _tick_phases_m(traverses)
        assert max(phases) - min(phases) < 1e-5
    assert any(len(t) >= 3 and t[0]["reason"] == t[1]["reason"] == "late" for t in retried)


def test_with_slip_retries_differ_and_sometimes_succeed() -> None:
    retried = _retried(_course_d_with_freeze(), range(12))
    assert len(retried) >= 2
    succeeded = 0
    for traverses in retried:
        if len(traverses) < 2:
            continue
        phases = _tick_phases_m(traverses)
        assert len(phases) == len(traverses)
        # every attempt is a physically new approach: a different phase of the ticks
        assert min(abs(a - b) for i, a in enumerate(phases) for b in phases[i + 1 :]) > 1e-5
        succeeded += traverses[-1]["passed"]
    assert succeeded >= 1
