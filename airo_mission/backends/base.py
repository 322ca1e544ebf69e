"""What every backend speaks: sensor frames in, commands out.

The engine decides from :class:`SensorFrame` alone, exactly as it would on
the robot; a backend never hands it simulator ground truth. Derived values
(θ3in, θ3, τ3) come from :mod:`airo_mission.robot.sensing`, not from each
backend.
"""

from __future__ import annotations

import abc
import enum
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, Self

if TYPE_CHECKING:
    from airo_mission.mission.model import Mission
    from airo_mission.mission.pipe import PipeNetwork
    from airo_mission.robot.params import RobotParams

__all__ = ["BackendContext", "Mode", "FaultFlag", "SensorFrame", "Command", "Backend", "BRAKE"]


class Mode(enum.IntEnum):
    """Joint-controller mode; the integer values are the CAN encoding."""

    IDLE = 0
    TORQUE = 1
    ANGLE = 2
    BRAKE = 3


class FaultFlag(enum.IntFlag):
    """Fault bits the robot reports (the CAN status frame's bit layout)."""

    NONE = 0
    OVER_TORQUE = 1
    SENSOR_RANGE = 2
    WATCHDOG = 4
    SUPPLY = 8


@dataclass(frozen=True, slots=True)
class SensorFrame:
    """One reading of the robot's sensors at the host's control period.

    Angles are potentiometer readings (ψ1 on the motor side, ψ2 on the joint
    side) in degrees; ``odometry_m`` is the distance driven along the pipe
    (signed: reversing lowers it); ``mode`` echoes the mode the firmware is in.
    """

    t_s: float
    seq: int
    psi1_deg: float
    psi2_deg: float
    odometry_m: float
    wheel_speed_mps: float
    roll_deg: float
    mode: Mode = Mode.IDLE
    faults: FaultFlag = FaultFlag.NONE


@dataclass(frozen=True, slots=True)
class Command:
    """What the host asks of the joint controller and the wheels for one period.

    ``torque_nm`` is τ3d (used in TORQUE mode), ``angle_deg`` is θ3d (used in
    ANGLE mode), ``wheel_speed_mps`` the drive speed (negative reverses),
    ``roll_rate_deg_s`` the roll around the pipe axis.
    """

    mode: Mode
    torque_nm: float = 0.0
    angle_deg: float = 0.0
    wheel_speed_mps: float = 0.0
    roll_rate_deg_s: float = 0.0


BRAKE = Command(Mode.BRAKE)
"""The safe-stop command: joint held, wheels braked."""


@dataclass(frozen=True)
class BackendContext:
    """Everything a backend may be built from; given to ``Backend.from_context``.

    ``options`` is the backend's own options model (``SimOptions``,
    ``CanOptions``, ...) or a plugin's raw mapping; ``seed`` overrides the
    options' seed when set (``dry-run --seed``); ``run_dir`` is where a backend
    keeps its own records (the CAN frame log).
    """

    mission: Mission
    pipe: PipeNetwork | None
    robot: RobotParams
    options: Any
    run_dir: Path | None = None
    seed: int | None = None


class Backend(abc.ABC):
    """A robot the engine can drive: the simulator, the CAN bus, a replayed log, a plugin.

    Lifecycle: ``open()`` once, then per tick ``read()`` and ``send()``;
    ``safe_stop()`` whenever something goes wrong (idempotent, best effort,
    callable from a signal-handler path); ``close()`` at the end (idempotent).
    A backend says in its docstring what it does not model.
    """

    #: Period of the host loop the backend expects [s] (the robot's 50 ms).
    period_s: float = 0.05
    #: True when the backend runs in simulated time (the engine may then run
    #: as fast as the CPU allows); False for hardware on the wall clock.
    simulated_time: bool = True
    #: True when the potentiometer readings always carry noise (analog pots, a
    #: simulator with noise on), so an exactly repeated reading means a stuck
    #: sensor (``safety.stuck_sensor_s``). False (the default) for anything
    #: that may legitimately repeat a value: digital encoders, a noise-free
    #: simulator, a plugin that does not say.
    noisy_sensors: bool = False

    @classmethod
    def check_options(cls, options: Any) -> None:
        """Raise ConfigError when these options cannot work (called before any run directory exists)."""
        return None  # most backends need no check

    @classmethod
    def from_context(cls, ctx: BackendContext) -> Backend:
        """Build the backend for a mission (the registry's factory)."""
        raise NotImplementedError(f"{cls.__name__} cannot be built from a mission")

    @abc.abstractmethod
    def open(self) -> None:
        """Connect to the robot (or build the simulation)."""

    @abc.abstractmethod
    def read(self) -> SensorFrame:
        """The newest sensor frame (for simulated backends: after advancing one period)."""

    @abc.abstractmethod
    def send(self, command: Command) -> None:
        """Send one command; it holds until the next one (or the robot's watchdog)."""

    @abc.abstractmethod
    def safe_stop(self) -> None:
        """Brake the robot now. Idempotent, never raises for a lost link."""

    @abc.abstractmethod
    def close(self) -> None:
        """Release the robot. Idempotent."""

    def ground_truth(self) -> dict[str, Any] | None:
        """What really happened, for evaluation only (campaigns, tests); None on hardware."""
        return None

    def identity(self) -> dict[str, Any]:
        """What the backend can say about the robot it drives (protocol, firmware, serial), for the record."""
        return {}

    def __enter__(self) -> Self:
        self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            if exc_type is not None:
                self.safe_stop()
        finally:
            self.close()
