"""The control laws of control/ (RC filter, PI/PID, eqs 13-16) and that the engine and firmware use them.

Bypassing the RC filter in the runner, or recoding a law inline with another
sign or gain, must make one of these fail.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from airo_mission.control.filters import RCFilter
from airo_mission.control.pid import PIController, PIDController, psi1_target_deg, psi2_target_deg
from airo_mission.engine.session import execute
from airo_mission.mission.loader import load_mission
from airo_mission.telemetry.rows import COLUMNS

MISSIONS = Path(__file__).resolve().parent.parent / "missions"


def test_rc_filter_step_response_is_the_first_order_one() -> None:
    fc, dt = 1.36, 0.05
    f = RCFilter(fc, dt)
    assert f.update(0.0) == 0.0  # the first sample initialises the output
    a = dt / (1.0 / (2 * math.pi * fc) + dt)
    y = 0.0
    for _ in range(1, 40):
        y += a * (1.0 - y)
        assert f.update(1.0) == pytest.approx(y, rel=1e-12)
    # after ~5 time constants it is within 1% of the step
    assert f.value is not None and f.value > 0.99


def test_rc_filter_lags_a_step_by_its_time_constant() -> None:
    fc, dt = 1.0, 0.001
    f = RCFilter(fc, dt)
    f.update(0.0)
    tau_s = 1.0 / (2 * math.pi * fc)
    n = round(tau_s / dt)
    for _ in range(n):
        out = f.update(1.0)
    assert out == pytest.approx(1 - math.exp(-1), abs=0.01)  # 63% after one time constant
    f.reset()
    assert f.value is None and f.update(5.0) == 5.0


@pytest.mark.parametrize(("fc", "dt"), [(0.0, 0.05), (-1.0, 0.05), (1.0, 0.0)])
def test_rc_filter_refuses_a_non_positive_cutoff_or_period(fc: float, dt: float) -> None:
    with pytest.raises(ValueError):
        RCFilter(fc, dt)


def test_the_runner_records_tau3_through_the_rc_filter() -> None:
    loaded = load_mission(MISSIONS / "course-A.yaml")
    result = execute(loaded, backend_name="sim", seed=3, record=False)
    rows = [line.rstrip("\n").split(",") for line in result.telemetry_lines[1:]]
    i_raw, i_filt = COLUMNS.index("tau3_nm"), COLUMNS.index("tau3_filtered_nm")
    f = RCFilter(loaded.mission.control.torque_filter_cutoff_hz, 0.05)
    worst = 0.0
    for row in rows:
        expected = f.update(float(row[i_raw]))
        worst = max(worst, abs(expected - float(row[i_filt])))
    # recorded at 4 decimals; the filter is fed the unrounded τ3, so allow a rounding walk
    assert worst < 2e-4
    # and it really filters: the filtered column is smoother than the raw one
    raw = [float(r[i_raw]) for r in rows]
    filt = [float(r[i_filt]) for r in rows]
    def roughness(xs: list[float]) -> float:
        return sum(abs(b - a) for a, b in zip(xs, xs[1:], strict=False))
    assert roughness(filt) < 0.5 * roughness(raw)


def test_pi_law_is_eq_16_with_a_clamped_integral() -> None:
    pi = PIController(kp=2.0, ki=10.0, integral_limit=0.05)
    assert pi.update(0.01, 0.1) == pytest.approx(2.0 * 0.01 + 10.0 * 0.001)
    for _ in range(100):
        out = pi.update(1.0, 0.1)
    assert out == pytest.approx(2.0 * 1.0 + 10.0 * 0.05)  # the integral stops at its limit
    pi.reset()
    assert pi.update(0.0, 0.1) == 0.0


def test_pid_law_is_eq_14_with_the_derivative_on_the_measurement() -> None:
    pid = PIDController(kp=1.0, ki=0.0, kd=0.5)
    assert pid.update(1.0, 10.0, 0.1) == pytest.approx(1.0)  # no rate on the first sample
    # the measurement rose by 1 in 0.1 s: −Kd·dψ/dt = −5; the error alone would give +1
    assert pid.update(1.0, 11.0, 0.1) == pytest.approx(1.0 - 0.5 * 10.0)


def test_setpoint_laws_are_eqs_13_and_15() -> None:
    # ψ1d = R1·(ψ2/R2 + τ3d/Ke), ψ2d = R2·θ3d
    assert psi1_target_deg(psi2_deg=-20.0, torque_nm=-1.0, r1=2.0, r2=4.0, ke_nm_per_deg=0.5) == pytest.approx(
        2.0 * (-5.0 - 2.0)
    )
    assert psi2_target_deg(10.0, 4.0) == 40.0
