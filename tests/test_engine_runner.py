"""Ticking the runner by hand on the real simulator: one trigger per state change, never per tick."""

from __future__ import annotations

from pathlib import Path

from airo_mission.backends.base import Mode
from airo_mission.engine.clock import SimClock
from airo_mission.engine.session import Session
from airo_mission.mission.loader import load_mission

MISSIONS = Path(__file__).resolve().parent.parent / "missions"


def _session(name: str, seed: int) -> Session:
    loaded = load_mission(MISSIONS / name)
    session = Session(loaded, backend_name="sim", seed=seed, record=False, clock=SimClock())
    session.build()
    return session


def test_tick_by_hand_until_the_end() -> None:
    session = _session("course-D.yaml", seed=1)
    runner, recorder = session.runner, session.recorder
    assert runner is not None and recorder is not None
    runner.start()
    ticks = 0
    while runner.tick():
        ticks += 1
    runner.close()
    assert runner.state.result == "completed" and runner.state.exit_code == 0
    rows = [line.split(",") for line in recorder.lines[1:]]
    assert len(rows) == runner.state.tick == ticks + 1
    states = [r[1] for r in rows]
    modes = [r[2] for r in rows]
    # torque control → angle control only in the traverse → torque control again
    first_angle = modes.index("ANGLE")
    assert set(modes[:first_angle]) == {"TORQUE"} and "TORQUE" in modes[first_angle:]
    assert all(s.endswith("_traverse") for s, m in zip(states, modes, strict=True) if m == "ANGLE")
    # triggers fire only on state changes: one transition event per change, plus begin and the last
    transitions = [e for e in recorder.events if e["event"] == "transition"]
    changes = sum(1 for a, b in zip(states, states[1:], strict=False) if a != b)
    assert len(transitions) == changes + 2
    assert [t["to"] for t in transitions][-1] == "completed"


def test_angle_commands_follow_eq17_from_the_trigger() -> None:
    import math

    session = _session("course-D.yaml", seed=2)
    runner, recorder = session.runner, session.recorder
    assert runner is not None and recorder is not None
    runner.start()
    trigger_t = None
    samples = []
    in_angle = False
    while runner.tick():
        cmd = runner.last_command
        assert cmd is not None
        if cmd.mode is Mode.ANGLE:
            if not in_angle:  # a new attempt's traverse: its own trigger
                detections = [e for e in recorder.events if e["event"] == "detection"]
                trigger_t = detections[-1]["t_s"]
            samples.append((runner.ctx.t_s, trigger_t, cmd.angle_deg))
        in_angle = cmd.mode is Mode.ANGLE
    runner.close()
    assert samples and trigger_t is not None
    for t, t_trigger, theta3d in samples[:20]:
        # eq. (17) with α = 35, β = 15, ω = 1.6, t from the trigger tick
        assert abs(theta3d - (-35.0 * math.cos(1.6 * (t - t_trigger)) + 15.0)) < 1e-9
