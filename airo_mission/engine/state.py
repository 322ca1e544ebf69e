"""``RunState``: the one mutable record of where a run is; only the runner writes it.

Everything else (the session, observers, a live view, a checkpoint) reads it
or folds the events the runner emits when it changes.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["RunState"]


@dataclass(slots=True)
class RunState:
    """Tick count, time, place and position in the mission of one run."""

    #: ticks so far (rows recorded, a resumed run counts the rows before it too)
    tick: int = 0
    #: time of the newest frame [s]
    t_s: float = 0.0
    #: time of the first frame of the run (the original run's for a resumed one) [s]
    t0_s: float | None = None
    #: odometry of the newest frame [m]
    distance_m: float = 0.0
    #: odometry where the mission started (``return`` drives back to it) [m]
    entry_odometry_m: float = 0.0
    #: the state machine's state (``step1_approach``)
    machine_state: str = "idle"
    #: index of the active step (None outside steps)
    step: int | None = None
    #: the active step's phase (None for plain steps)
    phase: str | None = None
    #: the active step's attempt (1-based; 0 outside steps)
    attempt: int = 0
    #: the operator (or a confirmation the mission asks for) holds the robot: wheels stopped, step paused
    held: bool = False
    hold_reason: str = ""
    #: held time so far (not counted by the mission timeout) [s]
    held_s: float = 0.0
    #: a jog is moving while held
    jogging: bool = False
    #: consecutive ticks whose ``read()`` failed
    frameless_ticks: int = 0
    #: checkpoints written so far (the next one is ``checkpoint_seq + 1``)
    checkpoint_seq: int = 0
    #: ``completed`` / ``aborted`` / ``faulted`` / ``interrupted`` once ended
    result: str | None = None
    #: why the run ended (or the first step failure so far)
    reason: str = ""
    exit_code: int | None = None

    @property
    def finished(self) -> bool:
        return self.result is not None
