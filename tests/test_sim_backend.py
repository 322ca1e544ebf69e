"""The sim backend's interface contract: lifecycle, watchdog, determinism, from_context."""

from __future__ import annotations

import math

import pytest
from sim_helpers import FORWARD, backend, drive

from airo_mission.backends.base import BRAKE, BackendContext, Command, FaultFlag, Mode
from airo_mission.backends.sim.backend import SimBackend
from airo_mission.errors import BackendError
from airo_mission.mission.loader import load_mission
from airo_mission.mission.model import NoiseOptions, SimOptions
from airo_mission.robot.params import RobotParams


def test_lifecycle_and_idempotent_close() -> None:
    b = SimBackend(None, RobotParams(), SimOptions())
    assert b.simulated_time and b.period_s == pytest.approx(0.05)
    with b:
        f1 = b.read()
        f2 = b.read()
        assert f2.t_s == pytest.approx(f1.t_s + 0.05)
        assert f2.seq == f1.seq + 1
        b.safe_stop()
        b.safe_stop()
    b.close()
    b.close()
    b.safe_stop()  # never raises, even closed
    with pytest.raises(BackendError):
        b.read()
    with pytest.raises(BackendError):
        b.send(FORWARD)


def test_straight_pipe_posture_and_slip_free_odometry() -> None:
    b = backend()
    frames = drive(b, FORWARD, 40)
    last = frames[-1]
    assert last.psi2_deg == pytest.approx(-46.03, abs=0.01)
    assert last.psi1_deg == pytest.approx(-34.46, abs=0.01)
    assert last.odometry_m == pytest.approx(40 * 0.05 * 0.05, abs=1e-9)
    assert last.wheel_speed_mps == pytest.approx(0.05)
    assert last.mode == Mode.TORQUE


def test_torque_loop_follows_a_new_target() -> None:
    b = backend()
    drive(b, FORWARD, 5)
    frames = drive(b, Command(Mode.TORQUE, torque_nm=-2.0, wheel_speed_mps=0.05), 20)
    r = RobotParams()
    tau = r.sea_stiffness_nm_per_deg * (frames[-1].psi1_deg / r.pot1_gear_ratio - frames[-1].psi2_deg / r.pot2_gear_ratio)
    assert tau == pytest.approx(-2.0, abs=0.01)
    # a harder push deflects the rubber: the joint closes slightly
    assert frames[-1].psi2_deg < -46.03


def test_speed_is_limited_and_reverse_lowers_odometry() -> None:
    b = backend()
    f = drive(b, Command(Mode.TORQUE, torque_nm=-1.0, wheel_speed_mps=1.0), 20)[-1]
    assert f.wheel_speed_mps == pytest.approx(0.08)
    assert f.odometry_m == pytest.approx(20 * 0.05 * 0.08)
    g = drive(b, Command(Mode.TORQUE, torque_nm=-1.0, wheel_speed_mps=-0.05), 10)[-1]
    assert g.odometry_m == pytest.approx(f.odometry_m - 10 * 0.05 * 0.05)


def test_watchdog_brakes_without_commands() -> None:
    b = backend()
    b.send(FORWARD)
    frames = [b.read() for _ in range(8)]
    assert frames[0].mode == Mode.TORQUE
    assert frames[-1].mode == Mode.BRAKE
    assert frames[-1].faults & FaultFlag.WATCHDOG
    stopped = frames[-1].odometry_m
    assert b.read().odometry_m == pytest.approx(stopped)
    b.send(FORWARD)  # a new command clears it
    f = b.read()
    assert f.mode == Mode.TORQUE and not (f.faults & FaultFlag.WATCHDOG)


def test_brake_and_safe_stop_hold_the_robot() -> None:
    b = backend()
    drive(b, FORWARD, 5)
    b.safe_stop()
    a = b.read()
    c = drive(b, BRAKE, 5)[-1]
    assert c.mode == Mode.BRAKE and c.odometry_m == pytest.approx(a.odometry_m)


def _frames(seed: int) -> list[tuple[float, ...]]:
    b = backend("D", seed=seed, noise=NoiseOptions())
    return [(f.psi1_deg, f.psi2_deg, f.odometry_m) for f in drive(b, FORWARD, 260)]


def test_same_seed_same_frames_other_seed_other_frames() -> None:
    assert _frames(3) == _frames(3)
    assert _frames(3) != _frames(4)


def test_from_context_uses_mission_seed_and_override(repo_root) -> None:
    lm = load_mission(repo_root / "missions" / "course-D.yaml")
    ctx = BackendContext(mission=lm.mission, pipe=lm.pipe, robot=lm.robot, options=lm.mission.backend.options, seed=11)
    b = SimBackend.from_context(ctx)
    assert isinstance(b, SimBackend)
    assert b.options.seed == 11
    assert b.control_torque_nm == pytest.approx(lm.mission.control.torque_nm)
    with b:
        f = b.read()
        assert math.isfinite(f.psi2_deg)
    raw = BackendContext(mission=lm.mission, pipe=None, robot=lm.robot, options={"seed": 2})
    assert SimBackend.from_context(raw).options.seed == 2


def test_bad_command_is_a_backend_error() -> None:
    b = backend()
    with pytest.raises(BackendError):
        b.send("go")  # type: ignore[arg-type]
