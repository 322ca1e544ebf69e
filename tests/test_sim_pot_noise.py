"""The two potentiometers' noise is independent in the simulator (docs/detection.md, 'What moves at contact loss').

The firmware model acts on noise-free readings, so nothing couples the host's
noisy ψ1 to the noise on ψ2: the fused channel of both pots has σ/√(1 + a²).
"""

from __future__ import annotations

import numpy as np

from airo_mission.backends.base import Command, Mode
from airo_mission.backends.sim.backend import SimBackend
from airo_mission.mission.model import NoiseOptions, SimOptions
from airo_mission.robot.params import robot_profile

ROBOT = robot_profile("airo-5.2")


def _pots(noise: NoiseOptions, ticks: int) -> tuple[np.ndarray, np.ndarray]:
    sim = SimBackend(None, ROBOT, SimOptions(seed=3, noise=noise), control_torque_nm=-1.0)
    cmd = Command(Mode.TORQUE, torque_nm=-1.0, wheel_speed_mps=0.05)
    p1, p2 = [], []
    with sim:
        for _ in range(ticks):
            sim.send(cmd)
            f = sim.read()
            p1.append(f.psi1_deg)
            p2.append(f.psi2_deg)
    return np.array(p1), np.array(p2)


def test_the_pots_noise_is_independent_and_the_fused_sigma_is_the_textbook_one() -> None:
    ticks = 6000
    q1, q2 = _pots(NoiseOptions(psi1_sigma_deg=0.0, psi2_sigma_deg=0.0, odometry_sigma_m_per_m=0.0), ticks)
    n1, n2 = _pots(NoiseOptions(), ticks)
    e1, e2 = (n1 - q1)[100:], (n2 - q2)[100:]
    # 1/sqrt(5900) = 0.013: a coupling through the torque loop would show as a large correlation
    assert abs(np.corrcoef(e1, e2)[0, 1]) < 0.05
    a = ROBOT.pot1_gear_ratio / ROBOT.pot2_gear_ratio
    fused = (a * e1 + e2) / (a * a + 1)
    assert abs(fused.std() / (0.25 / np.sqrt(1 + a * a)) - 1) < 0.04
