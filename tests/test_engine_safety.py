"""Per-frame safety checks, and the fault path for exceptions raised inside a step."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, ClassVar

import pytest
from pydantic import BaseModel, ConfigDict

from airo_mission.backends.base import BRAKE, BackendContext, Command, FaultFlag, Mode, SensorFrame
from airo_mission.engine.context import TickContext
from airo_mission.engine.safety import FaultKind, SafetyMonitor, SensorCheckFault
from airo_mission.engine.session import Session, backend_options
from airo_mission.engine.status import Status
from airo_mission.engine.steps.base import StepBehaviour, StepSpec
from airo_mission.mission.loader import load_mission
from airo_mission.mission.model import Safety
from airo_mission.registry import BACKENDS, STEPS, Registry
from airo_mission.robot.params import RobotParams


def _frame(seq: int, t_s: float, psi1: float = -34.46, psi2: float = -46.03, **kw: Any) -> SensorFrame:
    return SensorFrame(t_s=t_s, seq=seq, psi1_deg=psi1, psi2_deg=psi2, odometry_m=0.0,
                       wheel_speed_mps=0.0, roll_deg=0.0, **kw)


def _monitor(**safety: Any) -> SafetyMonitor:
    return SafetyMonitor(Safety(**safety), RobotParams())


def test_frames_that_do_not_advance_become_stale_after_the_timeout() -> None:
    m = _monitor(sensor_timeout_s=0.2)
    m.check(_frame(1, 0.05), 0.05, -1.0)
    for now in (0.10, 0.15, 0.20, 0.25):  # same seq and time: stale but within 0.2 s
        m.check(_frame(1, 0.05), now, -1.0)
    with pytest.raises(SensorCheckFault) as exc:
        m.check(_frame(1, 0.05), 0.30, -1.0)
    assert exc.value.kind == FaultKind.STALE


def test_a_repeated_time_with_a_new_seq_is_also_stale() -> None:
    m = _monitor(sensor_timeout_s=0.1)
    m.check(_frame(1, 0.05), 0.05, -1.0)
    m.check(_frame(2, 0.05), 0.10, -1.0)
    with pytest.raises(SensorCheckFault):
        m.check(_frame(3, 0.05), 0.20, -1.0)
    # a fresh frame resets the timer
    m2 = _monitor(sensor_timeout_s=0.1)
    for k in range(1, 20):
        m2.check(_frame(k, 0.05 * k), 0.05 * k, -1.0)


def test_a_pot_that_repeats_its_exact_reading_in_fresh_frames_is_stuck() -> None:
    """On a backend with noisy (analog) sensors: 0.5 s of one exact ψ2 reading while ψ1 lives."""
    m = SafetyMonitor(Safety(stuck_sensor_s=0.5), RobotParams(), noisy_sensors=True)
    for k in range(1, 11):  # ψ2 equal in frames 1..10: 0.45 s of sameness, tolerated
        m.check(_frame(k, 0.05 * k, psi1=-34.46 + 0.01 * k), 0.05 * k, -1.0)
    with pytest.raises(SensorCheckFault) as exc:
        m.check(_frame(11, 0.55, psi1=-34.0), 0.55, -1.0)
    assert exc.value.kind == FaultKind.STUCK
    assert "psi2 has read exactly -46.03 deg" in str(exc.value) and "stuck_sensor_s" in str(exc.value)


def test_a_changing_reading_a_noise_free_backend_or_null_never_trips_the_stuck_check() -> None:
    moving = SafetyMonitor(Safety(), RobotParams(), noisy_sensors=True)
    quiet = SafetyMonitor(Safety(), RobotParams(), noisy_sensors=False)  # digital encoders, noise-free sim
    off = SafetyMonitor(Safety(stuck_sensor_s=None), RobotParams(), noisy_sensors=True)
    for k in range(1, 200):
        wobble = 0.01 * (k % 2)  # one count of the DBC's 0.01° step is enough
        moving.check(_frame(k, 0.05 * k, psi1=-34.46 + wobble, psi2=-46.03 - wobble), 0.05 * k, -1.0)
        quiet.check(_frame(k, 0.05 * k), 0.05 * k, -1.0)
        off.check(_frame(k, 0.05 * k), 0.05 * k, -1.0)


def test_the_simulator_says_whether_its_readings_can_repeat() -> None:
    from airo_mission.backends.sim.backend import SimBackend
    from airo_mission.mission.model import NoiseOptions, SimOptions

    def noisy(**noise: float) -> bool:
        return SimBackend(None, RobotParams(), SimOptions(noise=NoiseOptions(**noise))).noisy_sensors

    assert noisy() is True
    assert noisy(psi2_sigma_deg=0.0) is False
    assert noisy(adc_step_deg=0.1) is False  # quantised readings may repeat


@pytest.mark.parametrize(
    "frame, tau, kind",
    [
        (_frame(1, 0.05, psi2=math.nan), -1.0, FaultKind.NAN),
        (_frame(1, 0.05, psi2=-300.0), -1.0, FaultKind.RANGE),
        (_frame(1, 0.05, psi1=400.0), -1.0, FaultKind.RANGE),
        (_frame(1, 0.05), -3.9, FaultKind.OVER_TORQUE),
        (_frame(1, 0.05, faults=FaultFlag.WATCHDOG), -1.0, FaultKind.ROBOT),
    ],
)
def test_bad_values_fault(frame: SensorFrame, tau: float, kind: str) -> None:
    with pytest.raises(SensorCheckFault) as exc:
        _monitor().check(frame, 0.05, tau)
    assert exc.value.kind == kind


class BrokenParams(BaseModel):
    model_config = ConfigDict(extra="ignore")
    after_s: float = 1.0


class BrokenStep(StepBehaviour):
    """A plugin-style step with a bug: it raises after ``after_s``."""

    Params: ClassVar[type[BaseModel]] = BrokenParams
    kind: ClassVar[str] = "broken"
    spec: ClassVar[StepSpec] = StepSpec()

    def enter(self, ctx: TickContext) -> None:
        super().enter(ctx)
        self.start_s = ctx.t_s

    def update(self, frame: SensorFrame, ctx: TickContext) -> tuple[Status, Command]:
        if ctx.t_s - self.start_s > self.params.after_s:
            raise ZeroDivisionError("bug in a plugin step")
        return Status.RUNNING, Command(Mode.TORQUE, torque_nm=-1.0, wheel_speed_mps=0.05)


def test_an_exception_in_a_step_faults_and_brakes(tmp_path: Path) -> None:
    mission = tmp_path / "m.yaml"
    mission.write_text("version: 1\nname: bug\nsteps:\n  - straight: {distance_m: 0.05}\n")
    loaded = load_mission(mission)
    # swap in the broken step kind for 'straight' through a registry scoped to this test
    steps = Registry(STEPS, "step", {"straight": BrokenStep}, use_entry_points=False)
    backend = Registry(BACKENDS, "backend").get("sim").from_context(
        BackendContext(loaded.mission, loaded.pipe, loaded.robot, backend_options(loaded, "sim"))
    )
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    session = Session(loaded, backend=backend, out_dir=run_dir, steps=steps)
    runner = session.build()
    result = session.run()
    assert result.summary["result"] == "faulted" and result.exit_code == 3
    assert "ZeroDivisionError" in result.summary["reason"]
    assert result.summary["steps"][0]["result"] == "faulted"
    assert runner.last_command == BRAKE
    assert (run_dir / "summary.json").exists()
    assert any(e["event"] == "fault" and e["kind"] == FaultKind.EXCEPTION for e in result.events)
