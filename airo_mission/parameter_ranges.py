"""Physical ranges of the parameters ``--set``/``--sweep`` take: a value outside is refused in one line.

Kept apart from :mod:`airo_mission.values` (command-line value parsing, which
:mod:`airo_mission.robot.params` uses) because the ranges are read off the
robot parameter model itself.
"""

from __future__ import annotations

from collections.abc import Mapping

from airo_mission.errors import ConfigError
from airo_mission.robot.params import RobotParams

__all__ = ["parameter_range", "check_parameter_range", "check_parameter_ranges", "RANGE_FACTOR"]


#: Physical ranges of the robot parameters whose AIRo-5.2 value is no guide (angles, ratios).
_EXPLICIT_RANGES: dict[str, tuple[float, float]] = {
    "rubber_exponent": (1.0, 10.0),
    "wheel_wall_friction_coefficient": (0.01, 2.0),
    # fitted drag, 0 by default (docs/simulator.md, "Fitted parameters"): up to the drive's peak traction
    "traverse_corner_resistance_n": (0.0, 808.0),
    "middle_joint_min_deg": (-180.0, 180.0),
    "middle_joint_max_deg": (-180.0, 180.0),
}
#: Inputs of the transient model that ``transient --set`` also takes.
_INPUT_RANGES: dict[str, tuple[float, float]] = {
    "gamma_deg": (-90.0, 90.0),
    "torque_nm": (-15.0, 15.0),
    "gravity_scale": (0.0, 10.0),
}
#: A robot parameter may be at most this factor away from the AIRo-5.2 value: a robot of
#: the same kind (a pipe crawler for 2-50 inch pipes) is well inside, 1e300 is not.
RANGE_FACTOR = 100.0


def parameter_range(name: str) -> tuple[float, float] | None:
    """The accepted ``[low, high]`` of a robot parameter or transient input, None for other names.

    Angles (``*_deg``, not ``*_per_deg``) lie in [-180, 180]; a positive quantity within a
    factor :data:`RANGE_FACTOR` of the AIRo-5.2 value (a damping or a
    resistance that may be 0 from 0); a few by hand (:data:`_EXPLICIT_RANGES`).
    Noise, trajectory and detector fields are bounded by their own models.
    """
    if name in _INPUT_RANGES:
        return _INPUT_RANGES[name]
    if name in _EXPLICIT_RANGES:
        return _EXPLICIT_RANGES[name]
    field = RobotParams.model_fields.get(name)
    if field is None or name == "name":
        return None
    if field.annotation is bool:  # a model switch (swept_turn_model): 0 = false, 1 = true
        return (0.0, 1.0)
    if name.endswith("_deg") and "_per_" not in name:  # an angle, not a stiffness per degree
        return (-180.0, 180.0)
    default = float(field.default)
    may_be_zero = any(getattr(m, "ge", None) == 0 for m in field.metadata)
    return (0.0 if may_be_zero else default / RANGE_FACTOR, default * RANGE_FACTOR)


def check_parameter_range(name: str, value: float, option: str = "--set") -> float:
    """``value`` if it is inside the physical range of ``name`` (see :func:`parameter_range`)."""
    bounds = parameter_range(name)
    field = RobotParams.model_fields.get(name)
    if field is not None and field.annotation is bool and value not in (0.0, 1.0):
        raise ConfigError(f"{option} {name}={value:g}: a switch, 0 (false) or 1 (true)")
    if bounds is not None and not bounds[0] <= value <= bounds[1]:
        raise ConfigError(
            f"{option} {name}={value:g}: outside the physical range [{bounds[0]:g}, {bounds[1]:g}] of this parameter"
        )
    return value


def check_parameter_ranges(values: Mapping[str, float], option: str = "--set") -> dict[str, float]:
    """Every ``name=value`` checked with :func:`check_parameter_range`; returns them unchanged."""
    return {name: check_parameter_range(name, value, option) for name, value in values.items()}
