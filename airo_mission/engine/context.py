"""What steps may see: the mission's configuration, and this tick's derived values.

:class:`MissionContext` is built once per run (configuration only, no
robot). :class:`TickContext` is one mutable object the runner refreshes every
tick with the frame's derived values (θ3in, θ3, τ3 from the sensing chain),
so steps read them without recomputing and nothing is allocated per tick. A
step reports things worth remembering through :meth:`TickContext.event`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from airo_mission.mission.model import Mission
from airo_mission.mission.pipe import PipeNetwork
from airo_mission.registry import Registry
from airo_mission.robot.params import RobotParams

__all__ = ["MissionContext", "TickContext"]


@dataclass
class MissionContext:
    """Run-wide configuration handed to every step's ``__init__``."""

    mission: Mission
    robot: RobotParams
    pipe: PipeNetwork | None
    detectors: Registry
    #: Replaces every tbranch's detector (replay, campaigns): ``{NAME: {params}}``.
    detector_override: dict[str, dict[str, Any]] | None = None
    #: The run directory (set by the session once it is claimed; None: recorded in memory)
    run_dir: Path | None = None
    #: True when the run is on the wall clock (a capture then runs beside the control loop)
    realtime: bool = False
    #: The newest telemetry rows, oldest first (set by the session when a step captures)
    recent_rows: Callable[[], Sequence[Any]] = field(default=lambda: ())

    @property
    def torque_nm(self) -> float:
        return self.mission.control.torque_nm

    @property
    def speed_mps(self) -> float:
        return self.mission.control.speed_mps


@dataclass
class TickContext:
    """Per-tick values the runner computes once and steps read (and a few they write)."""

    emit: Callable[[str, dict[str, Any]], None]
    t_s: float = 0.0
    odometry_m: float = 0.0
    theta3in_deg: float = 0.0
    theta3_deg: float = 0.0
    tau3_nm: float = 0.0
    tau3_filtered_nm: float = 0.0
    #: Written by the active detector's step: the ψ2 change it sees [deg] (NaN = none).
    delta_psi2_deg: float = math.nan
    #: Written by the active detector's step: its test value, in its own units (NaN = none).
    detector_statistic: float = math.nan
    #: Odometry where the mission started (``return`` and ``on_abort: return`` drive back to it).
    entry_odometry_m: float = 0.0
    #: Free-form per-run notes a plugin step may keep.
    notes: dict[str, Any] = field(default_factory=dict)

    def event(self, name: str, **data: Any) -> None:
        """Record an event (detection, retry, inspection, ...) at this tick's time and place."""
        self.emit(name, data)
