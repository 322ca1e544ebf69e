"""Sensor noise statistics and injected faults of the sim backend."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_helpers import FORWARD, backend, drive

from airo_mission.backends.base import FaultFlag
from airo_mission.errors import BackendError
from airo_mission.mission.model import FaultInjection, NoiseOptions
from airo_mission.robot.params import RobotParams


def _psi2(noise: NoiseOptions, n: int = 600) -> np.ndarray:
    b = backend(None, seed=5, noise=noise)
    return np.array([f.psi2_deg for f in drive(b, FORWARD, n)])


def test_white_noise_has_the_configured_sigma() -> None:
    x = _psi2(NoiseOptions())
    assert x.mean() == pytest.approx(-46.03, abs=0.05)
    assert x.std() == pytest.approx(0.25, rel=0.1)
    lag1 = np.corrcoef(x[:-1], x[1:])[0, 1]
    assert abs(lag1) < 0.15


def test_ar1_noise_is_correlated_with_the_same_sigma() -> None:
    x = _psi2(NoiseOptions(ar1_coefficient=0.8), 2000)
    assert np.corrcoef(x[:-1], x[1:])[0, 1] == pytest.approx(0.8, abs=0.08)
    assert x.std() == pytest.approx(0.25, rel=0.2)


def test_quantisation_spikes_and_drift() -> None:
    q = _psi2(NoiseOptions(psi2_sigma_deg=0.0, adc_step_deg=0.1), 20)
    assert np.allclose(q / 0.1, np.round(q / 0.1))
    s = _psi2(NoiseOptions(psi2_sigma_deg=0.0, spike_rate_hz=2.0, spike_amplitude_deg=5.0), 400)
    spikes = np.abs(s - np.median(s)) > 4.0
    assert 10 < spikes.sum() < 70
    d = _psi2(NoiseOptions(psi2_sigma_deg=0.0, drift_deg_per_s=0.1), 200)
    assert d[-1] - d[0] == pytest.approx(0.1 * 199 * 0.05, rel=0.02)


def test_odometry_noise_grows_with_distance() -> None:
    b = backend(None, seed=9, noise=NoiseOptions(odometry_sigma_m_per_m=0.05))
    f = drive(b, FORWARD, 400)[-1]
    true = 400 * 0.05 * 0.05
    assert f.odometry_m != pytest.approx(true, abs=1e-12)
    assert abs(f.odometry_m - true) < 0.2


def _faulted(kind: str) -> list:
    b = backend(None, faults=[FaultInjection(kind=kind, at_s=0.5, duration_s=0.5)])
    out = []
    for _ in range(30):
        b.send(FORWARD)
        try:
            out.append(b.read())
        except BackendError:
            out.append(None)
    return out


def test_freeze_repeats_frames_and_seq() -> None:
    fr = _faulted("freeze")
    frozen = fr[9:19]
    assert all(f is fr[9] for f in frozen[1:]) or all(f.seq == fr[9].seq for f in frozen)
    assert fr[20].seq > fr[9].seq and fr[20].t_s > fr[9].t_s


def test_out_of_range_nan_and_torque_spike() -> None:
    r = RobotParams()
    oor = _faulted("out_of_range")[12]
    assert oor.faults & FaultFlag.SENSOR_RANGE and oor.psi2_deg / r.pot2_gear_ratio > r.middle_joint_max_deg
    nan = _faulted("nan")[12]
    assert math.isnan(nan.psi1_deg) and math.isnan(nan.psi2_deg)
    spike = _faulted("torque_spike")[12]
    tau = r.sea_stiffness_nm_per_deg * (spike.psi1_deg / r.pot1_gear_ratio - spike.psi2_deg / r.pot2_gear_ratio)
    assert spike.faults & FaultFlag.OVER_TORQUE and tau > r.peak_torque_nm
    assert not (_faulted("nan")[25].faults & FaultFlag.SENSOR_RANGE)


def test_comm_loss_raises_and_the_watchdog_brakes() -> None:
    fr = _faulted("comm_loss")
    assert fr[8] is not None and all(f is None for f in fr[10:19])
    after = fr[21]
    assert after is not None and after.mode.name == "TORQUE"  # commands flow again
    b = backend(None, faults=[FaultInjection(kind="comm_loss", at_s=0.2, duration_s=0.6)])
    frames = []
    for _ in range(20):
        b.send(FORWARD)
        try:
            frames.append(b.read())
        except BackendError:
            pass
    assert any(f.faults & FaultFlag.WATCHDOG for f in frames)
