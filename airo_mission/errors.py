"""The project's own error types.

Every error that bad input can cause is one of these, so the command line can
turn it into a clear message and an exit code instead of a traceback. Each
subclass also inherits the matching builtin where one fits (like python-can's
``CanTimeoutError(CanError, TimeoutError)``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = [
    "AiroMissionError",
    "ErrorItem",
    "MissionFileError",
    "UnknownNameError",
    "BackendError",
    "SensorFault",
    "StaleSensorError",
    "ConfigError",
]


class AiroMissionError(Exception):
    """Base of every error this project raises on purpose."""


@dataclass(frozen=True)
class ErrorItem:
    """One problem in one input file, with its position (1-based line and column).

    ``path`` is the dotted field path (``steps.1.tbranch.retry.attempts``);
    ``line``/``column`` are 0 when the problem has no position (a missing file).
    """

    file: str
    line: int
    column: int
    path: str
    message: str

    def format(self) -> str:
        """The ``FILE:LINE:COL: path: message`` line of the command-line contract."""
        where = self.path or "<root>"
        return f"{self.file}:{self.line}:{self.column}: {where}: {self.message}"

    def as_dict(self) -> dict[str, object]:
        return {"line": self.line, "column": self.column, "path": self.path, "message": self.message}


@dataclass
class MissionFileError(AiroMissionError, ValueError):
    """A mission or pipe file could not be loaded; ``errors`` lists every problem found.

    Raised for YAML syntax errors, forbidden tags, aliases, duplicate keys,
    size/depth caps, schema violations and infeasible step sequences alike.
    """

    file: str
    errors: list[ErrorItem] = field(default_factory=list)

    def __post_init__(self) -> None:
        super().__init__(self.__str__())

    def __str__(self) -> str:
        return "\n".join(e.format() for e in self.errors) or f"{self.file}: invalid"


class UnknownNameError(AiroMissionError, LookupError):
    """A backend, step kind, detector, robot profile or parameter name is not known.

    The message carries a "did you mean" suggestion when one is close.
    """


class ConfigError(AiroMissionError, ValueError):
    """A command-line option or override (``--set NAME=VALUE``) is invalid."""


class BackendError(AiroMissionError, RuntimeError):
    """A backend could not open, talk to or close its robot (bus down, emulator gone)."""


class SensorFault(AiroMissionError, RuntimeError):
    """Sensor data cannot be trusted (stale, out of range, NaN): the robot must stop."""


class StaleSensorError(SensorFault):
    """No fresh sensor data for longer than ``safety.sensor_timeout_s`` (a link down, a robot silent).

    Raised by a backend that judges staleness itself (the CAN backend's per-message
    timeouts); the runner reports it as the fault kind ``stale_sensor``.
    """
