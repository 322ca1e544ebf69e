"""Every failure trigger with scripted frames, fired at exactly the tick it should: not later, not never.

Missed junction, stalls, tracking error, attempt timeout and joint overload
are step outcomes (the step behaviours ticked by hand); stale sensor, stuck
sensor, over-torque and comm loss are safety faults (the safety monitor, and
the runner on a scripted backend for lost frames). Each test asserts the
tick it fires on, so delaying a trigger by a tick (or disabling it) fails.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pytest

from airo_mission.backends.base import Backend, Command, FaultFlag, Mode, SensorFrame
from airo_mission.engine.context import MissionContext, TickContext
from airo_mission.engine.safety import FaultKind, SafetyMonitor, SensorCheckFault
from airo_mission.engine.session import Session
from airo_mission.engine.status import Status
from airo_mission.engine.steps.base import StepBehaviour
from airo_mission.engine.steps.straight import StraightBehaviour
from airo_mission.engine.steps.tbranch import (
    TRACKING_GRACE_S,
    TRAVERSE_TORQUE_FRACTION,
    TBranchBehaviour,
)
from airo_mission.errors import BackendError
from airo_mission.mission.loader import LoadedMission, load_mission_text
from airo_mission.registry import DETECTORS, Registry
from airo_mission.robot.params import RobotParams

DT = 0.05
ROBOT = RobotParams()
PSI1, PSI2 = -34.46, -46.03  # the resting posture's pots (θ3 ≈ −18.4°, τ3 = −1 Nm)

MISSION = """\
version: 1
name: triggers
steps:
  - tbranch:
      exit: branch
      detector: {moving_average: {threshold_deg: 5.0, min_samples: 10}}
      search_m: 0.2
      timeout_s: 3.0
  - straight: {distance_m: 0.5}
"""


@pytest.fixture(scope="module")
def loaded() -> LoadedMission:
    return load_mission_text(MISSION, "<triggers>")


def frame(k: int, *, odo: float, psi1: float = PSI1, psi2: float = PSI2, seq: int | None = None,
          t: float | None = None) -> SensorFrame:
    return SensorFrame(t_s=DT * (k + 1) if t is None else t, seq=k + 1 if seq is None else seq, psi1_deg=psi1,
                       psi2_deg=psi2, odometry_m=odo, wheel_speed_mps=0.05, roll_deg=0.0)


def drive(step: StepBehaviour, phase: str | None, frames: Sequence[SensorFrame],
          derive: Callable[[SensorFrame, TickContext], None] | None = None) -> tuple[int, str]:
    """Tick ``step`` in ``phase`` over ``frames``; (index of the frame it ended on, trigger)."""
    ctx = TickContext(emit=lambda name, data: None)
    ctx.t_s, ctx.odometry_m = frames[0].t_s - DT, frames[0].odometry_m
    step.enter(ctx)
    if phase is not None:
        step.enter_phase(phase, ctx)
    for k, f in enumerate(frames):
        ctx.t_s, ctx.odometry_m = f.t_s, f.odometry_m
        ctx.theta3in_deg, ctx.theta3_deg = f.psi1_deg / ROBOT.pot1_gear_ratio, f.psi2_deg / ROBOT.pot2_gear_ratio
        ctx.tau3_nm = ROBOT.sea_stiffness_nm_per_deg * (ctx.theta3in_deg - ctx.theta3_deg)
        if derive is not None:
            derive(f, ctx)
        status, _ = step.update(f, ctx)
        if status is not Status.RUNNING:
            assert step.outcome is not None
            return k, step.outcome.event
    return -1, ""


def tbranch(loaded: LoadedMission) -> TBranchBehaviour:
    ctx = MissionContext(loaded.mission, loaded.robot, loaded.pipe, Registry(DETECTORS, "detector"))
    params = loaded.mission.steps[0].tbranch  # type: ignore[union-attr]
    return TBranchBehaviour(params, 0, ctx)


def test_missed_junction_fires_on_the_tick_the_search_window_is_used_up(loaded: LoadedMission) -> None:
    step = tbranch(loaded)
    frames = [frame(k, odo=0.0025 * k) for k in range(200)]
    k, trigger = drive(step, "approach", frames)
    # armed at odometry 0 (the frame before the first); search_m 0.2 used up at k = 80
    assert (trigger, k) == ("missed_junction", 80)


def test_approach_stall_fires_after_exactly_one_second_without_progress(loaded: LoadedMission) -> None:
    step = tbranch(loaded)
    frames = [frame(k, odo=0.1) for k in range(100)]
    k, trigger = drive(step, "approach", frames)
    assert trigger == "approach_stalled"
    assert frames[k].t_s - (frames[0].t_s - DT) == pytest.approx(1.0)  # 1 s after arming, not a tick later


def test_straight_stall_fires_after_one_second(loaded: LoadedMission) -> None:
    ctx = MissionContext(loaded.mission, loaded.robot, loaded.pipe, Registry(DETECTORS, "detector"))
    step = StraightBehaviour(loaded.mission.steps[1].straight, 1, ctx)  # type: ignore[union-attr]
    frames = [frame(k, odo=0.01 + 0.006 * min(k, 10)) for k in range(100)]
    k, trigger = drive(step, None, frames)
    assert trigger == "stalled"
    assert frames[k].t_s - frames[10].t_s == pytest.approx(1.0)  # progress stopped at k = 10


def test_tracking_error_fires_after_the_grace_time(loaded: LoadedMission) -> None:
    step = tbranch(loaded)
    # θ3 stuck at the resting −18.4° while θ3d starts at β − α = −20° and rises: bad once |θ3 − θ3d| > 15°
    frames = [frame(k, odo=0.5 + 0.0025 * k) for k in range(200)]
    k, trigger = drive(step, "traverse", frames)
    assert trigger == "tracking_error"
    t_trigger = frames[0].t_s - DT
    theta3 = PSI2 / ROBOT.pot2_gear_ratio
    bad = [f for f in frames if abs(theta3 - (-35 * math.cos(1.6 * (f.t_s - t_trigger)) + 15)) > 15.0]
    # fires on the first tick more than TRACKING_GRACE_S after the first bad one
    first_bad = bad[0].t_s
    expected = next(f for f in frames if f.t_s - first_bad > TRACKING_GRACE_S)
    assert frames[k] == expected
    assert frames[k].t_s - first_bad == pytest.approx(TRACKING_GRACE_S, abs=DT + 1e-9)


def test_attempt_timeout_fires_on_the_first_tick_past_timeout_s(loaded: LoadedMission) -> None:
    step = tbranch(loaded)
    frames = [frame(k, odo=0.5 + 0.0025 * k) for k in range(200)]
    # follow θ3d exactly so only the timeout can end the traverse (timeout_s 3 < the 3.93 s trajectory)
    def follow(f: SensorFrame, ctx: TickContext) -> None:
        ctx.theta3_deg = -35 * math.cos(1.6 * (f.t_s - (frames[0].t_s - DT))) + 15
        ctx.tau3_nm = -1.0
    k, trigger = drive(step, "traverse", frames, follow)
    assert trigger == "attempt_timeout"
    elapsed = frames[k].t_s - (frames[0].t_s - DT)
    assert 3.0 < elapsed <= 3.0 + DT + 1e-9


def test_joint_overload_fires_on_the_first_tick_over_the_limit(loaded: LoadedMission) -> None:
    step = tbranch(loaded)
    limit = TRAVERSE_TORQUE_FRACTION * loaded.mission.safety.max_joint_torque_nm
    frames = [frame(k, odo=0.5 + 0.0025 * k) for k in range(40)]

    def load(f: SensorFrame, ctx: TickContext) -> None:
        ctx.theta3_deg = -35 * math.cos(1.6 * (f.t_s - (frames[0].t_s - DT))) + 15
        ctx.tau3_nm = -1.0 if f.seq < 20 else -(limit + 0.01)
    k, trigger = drive(step, "traverse", frames, load)
    assert (trigger, frames[k].seq) == ("joint_overload", 20)


# ------------------------------------------------------------------ safety faults


def monitor(loaded: LoadedMission, noisy: bool = True) -> SafetyMonitor:
    return SafetyMonitor(loaded.mission.safety, loaded.robot, noisy_sensors=noisy)


def first_fault(mon: SafetyMonitor, frames: Sequence[SensorFrame], clock: Sequence[float],
                tau3: float = -1.0) -> tuple[int, str]:
    for k, (f, now) in enumerate(zip(frames, clock, strict=True)):
        try:
            mon.check(f, now, tau3)
        except SensorCheckFault as exc:
            return k, exc.kind
    return -1, ""


def test_stale_sensor_fires_once_frames_stop_for_longer_than_the_timeout(loaded: LoadedMission) -> None:
    mon = monitor(loaded)
    # fresh frames until k = 10, then the same frame again and again
    frames = [frame(min(k, 10), odo=0.0025 * min(k, 10), psi1=PSI1 + 0.01 * min(k, 10), psi2=PSI2 + 0.01 * min(k, 10))
              for k in range(30)]
    clock = [DT * (k + 1) for k in range(30)]
    k, kind = first_fault(mon, frames, clock)
    assert kind == FaultKind.STALE
    # sensor_timeout_s 0.2: the first tick more than 0.2 s after the last fresh frame (at k = 10)
    assert k == 15


@pytest.mark.parametrize("stuck_pot", [1, 2])
def test_stuck_sensor_fires_after_stuck_sensor_s_of_identical_readings(loaded: LoadedMission, stuck_pot: int) -> None:
    mon = monitor(loaded)
    stuck_s = loaded.mission.safety.stuck_sensor_s
    assert stuck_s is not None
    n = 60
    moving = [0.01 * (k % 3) for k in range(n)]  # the other pot keeps changing
    frames = [
        frame(k, odo=0.0025 * k, psi1=PSI1 + (0.0 if stuck_pot == 1 else moving[k]),
              psi2=PSI2 + (0.0 if stuck_pot == 2 else moving[k]))
        for k in range(n)
    ]
    k, kind = first_fault(mon, frames, [f.t_s for f in frames])
    assert kind == FaultKind.STUCK
    assert frames[k].t_s - frames[0].t_s == pytest.approx(stuck_s)
    fresh = monitor(loaded)  # the message names the stuck pot
    with pytest.raises(SensorCheckFault, match=f"^psi{stuck_pot} has read exactly"):
        for f in frames[: k + 1]:
            fresh.check(f, f.t_s, -1.0)
    # a noise-free backend may repeat a value: no stuck check there
    assert first_fault(monitor(loaded, noisy=False), frames, [f.t_s for f in frames]) == (-1, "")


def test_over_torque_and_robot_faults_fire_on_their_frame(loaded: LoadedMission) -> None:
    mon = monitor(loaded)
    frames = [frame(k, odo=0.0025 * k, psi1=PSI1 + 0.01 * k, psi2=PSI2 + 0.01 * k) for k in range(5)]
    limit = loaded.mission.safety.max_joint_torque_nm
    with pytest.raises(SensorCheckFault) as err:
        for k, f in enumerate(frames):
            mon.check(f, f.t_s, -1.0 if k < 3 else -(limit + 0.01))
    assert err.value.kind == FaultKind.OVER_TORQUE and k == 3
    bad = SensorFrame(t_s=1.0, seq=99, psi1_deg=PSI1, psi2_deg=PSI2, odometry_m=0.0, wheel_speed_mps=0.0,
                      roll_deg=0.0, faults=FaultFlag.WATCHDOG)
    with pytest.raises(SensorCheckFault) as err:
        monitor(loaded).check(bad, 1.0, -1.0)
    assert err.value.kind == FaultKind.ROBOT


class ScriptedBackend(Backend):
    """Frames from a script; ``None`` in the script is a lost frame (``read()`` raises BackendError)."""

    simulated_time = True

    def __init__(self, script: Sequence[SensorFrame | None]) -> None:
        self.script = list(script)
        self.sent: list[Command] = []
        self.k = 0

    def open(self) -> None: ...

    def read(self) -> SensorFrame:
        item = self.script[min(self.k, len(self.script) - 1)]
        self.k += 1
        if item is None:
            raise BackendError("frame lost")
        return item

    def send(self, command: Command) -> None:
        self.sent.append(command)

    def safe_stop(self) -> None:
        self.sent.append(Command(Mode.BRAKE))

    def close(self) -> None: ...


def test_comm_loss_faults_after_sensor_timeout_and_brakes(loaded: LoadedMission, tmp_path: Path) -> None:
    live = [frame(k, odo=0.0025 * k, psi1=PSI1 + 0.01 * (k % 3)) for k in range(20)]
    backend = ScriptedBackend([*live, *[None] * 20])
    session = Session(loaded, backend=backend, out_dir=tmp_path / "run")
    result = session.run()
    assert result.summary["result"] == "faulted" and result.summary["reason"].startswith(FaultKind.STALE)
    rows = (tmp_path / "run" / "telemetry.csv").read_text().splitlines()[1:]
    # 20 live ticks, then frameless ticks while ≤ 0.2 s have passed since the last fresh frame (4 ticks)
    assert len(rows) == 20 + 4
    assert rows[-1] == rows[19]  # a frameless tick repeats the last row
    assert backend.sent[-2].mode is Mode.BRAKE  # the brake went out (then the backend's own safe stop)
    events: list[dict[str, Any]] = result.events
    assert [e["event"] for e in events if e["event"] in ("frames_lost", "fault")] == ["frames_lost", "fault"]
