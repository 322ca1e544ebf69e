"""Shared drivers for the simulator tests: run the real backend with scripted commands."""

from __future__ import annotations

from airo_mission.backends.base import Command, Mode, SensorFrame
from airo_mission.backends.sim.backend import SimBackend
from airo_mission.control.trajectory import cosine_angle_deg
from airo_mission.mission.loader import load_pipe
from airo_mission.mission.model import NoiseOptions, SimOptions
from airo_mission.robot.params import RobotParams

QUIET = NoiseOptions(
    psi1_sigma_deg=0.0, psi2_sigma_deg=0.0, odometry_sigma_m_per_m=0.0, wheel_slip_sigma=0.0, wall_friction_sigma_ln=0.0
)
FORWARD = Command(Mode.TORQUE, torque_nm=-1.0, wheel_speed_mps=0.05)
BACK = Command(Mode.TORQUE, torque_nm=-1.0, wheel_speed_mps=-0.05)


def backend(
    course: str | None = None, seed: int = 1, noise: NoiseOptions = QUIET, robot: RobotParams | None = None, **kw: object
) -> SimBackend:
    pipe = load_pipe(f"courses/{course}") if course else None
    b = SimBackend(pipe, robot or RobotParams(), SimOptions(seed=seed, noise=noise, **kw))  # type: ignore[arg-type]
    b.open()
    return b


def drive(b: SimBackend, command: Command, ticks: int) -> list[SensorFrame]:
    out = []
    for _ in range(ticks):
        b.send(command)
        out.append(b.read())
    return out


def angle_trajectory(
    b: SimBackend, ticks: int, omega: float = 1.6, speed: float = 0.05, alpha: float = 35.0, beta: float = 15.0
) -> list[SensorFrame]:
    out = []
    for k in range(ticks):
        b.send(Command(Mode.ANGLE, angle_deg=cosine_angle_deg(k * b.period_s, alpha, beta, omega), wheel_speed_mps=speed))
        out.append(b.read())
    return out


def ticks_to_contact_loss(b: SimBackend, speed: float = 0.05) -> int:
    """Ticks at ``speed`` until the head has just passed the first tee's edge."""
    tee = next(sp for sp in b.plant.spans if sp.kind == "tee")
    return int((tee.start_m - b.plant.head_m) / (speed * b.period_s)) + 1
