"""Values typed on the command line: ``--set NAME=VALUE``, ``--sweep NAME=V1,V2,...``, ``--detector``, ``--seed``.

One parser for every option that takes numbers, so each gives the same clear
message for a missing ``=``, a non-number, NaN or infinity, an over-long
value; one for the ``--detector NAME[:k=v,...]`` of ``dry-run``,
``campaign`` and ``replay`` (finite numbers, no empty spec, no repeated
key); one for ``--seed``; and the physical range of every robot parameter
``--set``/``--sweep`` may change (:func:`check_parameter_range`), so
``--set spring_stiffness_nm_per_deg=1e300`` is refused instead of turning
the physics into NaN. docs/security.md, "Command-line values", lists them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from airo_mission.errors import ConfigError
from airo_mission.printable import printable

__all__ = [
    "parse_finite",
    "split_assignment",
    "parse_number_list",
    "parse_detector",
    "parse_seed",
    "check_seed",
    "MAX_SEED",
    "MAX_VALUE_CHARS",
    "parameter_range",
    "check_parameter_range",
    "check_parameter_ranges",
]

#: Exclusive upper bound of a simulator seed (``SimOptions.seed`` is below 2**63).
MAX_SEED = 2**63

#: Longest number a value may be written with: no number a robot needs is longer, and a
#: 5,000-digit integer would otherwise meet Python's int-conversion limit with a traceback.
MAX_VALUE_CHARS = 64


def _show(text: str) -> str:
    """A value quoted in a message: escaped, and shortened when long."""
    t = printable(text.strip())
    return t if len(t) <= 40 else t[:37] + "..."


def parse_finite(text: str, what: str) -> float:
    """``text`` as a finite float; ``what`` names the option in the error (``--set K``)."""
    if len(text) > MAX_VALUE_CHARS:
        raise ConfigError(f"{what}: '{_show(text)}' is longer than {MAX_VALUE_CHARS} characters; not a number")
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"{what}: '{_show(text)}' is not a number") from None
    if not math.isfinite(value):
        raise ConfigError(f"{what}: values must be finite, got '{_show(text)}'")
    return value


def parse_seed(text: str, option: str = "--seed") -> int:
    """``text`` as a simulator seed, an integer in [0, 2**63); ConfigError otherwise."""
    t = text.strip()
    if len(t) > MAX_VALUE_CHARS or not t.lstrip("+-").isdigit() or not t.isascii():
        raise ConfigError(f"{option} expects an integer in [0, 2**63), got '{_show(text)}'")
    value = int(t)
    if not 0 <= value < MAX_SEED:
        raise ConfigError(f"{option} expects an integer in [0, 2**63), got {_show(t)}")
    return value


def check_seed(seed: int | None, option: str = "--seed") -> int | None:
    """An argparse-parsed ``--seed`` checked before anything runs or is written (None: not given)."""
    if seed is not None and not 0 <= seed < MAX_SEED:
        raise ConfigError(f"{option} expects an integer in [0, 2**63), got {_show(str(seed))}")
    return seed


def split_assignment(text: str, option: str, shape: str) -> tuple[str, str]:
    """``NAME=REST`` into its stripped name and the raw rest; ``shape`` is shown on error."""
    name, sep, rest = text.partition("=")
    if not sep or not name.strip():
        raise ConfigError(f"{option} expects {shape}, got '{text}'")
    return name.strip(), rest


def parse_number_list(text: str, option: str = "--sweep") -> tuple[str, list[float]]:
    """``NAME=V1,V2,...`` into the name and its finite values (at least one, none empty)."""
    name, rest = split_assignment(text, option, "NAME=V1,V2,...")
    parts = [p.strip() for p in rest.split(",")]
    if not rest.strip() or any(not p for p in parts):
        raise ConfigError(f"{option} {name}: expected a comma-separated list of numbers, got '{rest}'")
    return name, [parse_finite(p, f"{option} {name}") for p in parts]


def _scalar(text: str, what: str) -> Any:
    """``true``/``false`` → bool, ``10`` → int, ``0.8`` → float (finite only), anything else stays text."""
    stripped = text.strip()
    if not stripped:
        raise ConfigError(f"{what}: empty value")
    if len(stripped) > MAX_VALUE_CHARS:
        raise ConfigError(f"{what}: '{_show(stripped)}' is longer than {MAX_VALUE_CHARS} characters")
    lowered = stripped.lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    try:
        return int(stripped)
    except ValueError:
        pass
    try:
        value = float(stripped)
    except ValueError:
        return stripped
    if not math.isfinite(value):
        raise ConfigError(f"{what}: values must be finite, got '{_show(stripped)}'")
    return value


def parse_detector(spec: str) -> dict[str, dict[str, Any]]:
    """``moving_average:threshold_deg=0.8,min_samples=10`` → ``{name: {param: value}}``.

    Refused here: an empty spec or name, an empty or malformed parameter, a
    key given twice, a non-finite number. The name and parameters are then
    checked by the registry and the detector's own model, with the same
    messages as in a mission file.
    """
    shape = f"--detector expects NAME[:k=v,...], got '{_show(spec)}'"
    name, colon, params = spec.partition(":")
    name = name.strip()
    if not name:
        raise ConfigError(shape)
    out: dict[str, Any] = {}
    if colon and not params.strip():
        raise ConfigError(f"{shape}: nothing after ':'")
    for item in (s.strip() for s in params.split(",")) if colon else ():
        key, sep, value = item.partition("=")
        key = key.strip()
        if not item:
            raise ConfigError(f"{shape}: an empty parameter between commas")
        if not sep or not key:
            raise ConfigError(f"--detector parameter expects k=v, got '{_show(item)}'")
        if key in out:
            raise ConfigError(f"--detector {name}: parameter '{_show(key)}' is given twice")
        out[key] = _scalar(value, f"--detector {name}: {_show(key)}")
    return {name: out}


#: Physical ranges of the robot parameters whose AIRo-5.2 value is no guide (angles, ratios).
_EXPLICIT_RANGES: dict[str, tuple[float, float]] = {
    "rubber_exponent": (1.0, 10.0),
    "wheel_wall_friction_coefficient": (0.01, 2.0),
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
    from airo_mission.robot.params import RobotParams

    field = RobotParams.model_fields.get(name)
    if field is None or name == "name":
        return None
    if name.endswith("_deg") and "_per_" not in name:  # an angle, not a stiffness per degree
        return (-180.0, 180.0)
    default = float(field.default)
    may_be_zero = any(getattr(m, "ge", None) == 0 for m in field.metadata)
    return (0.0 if may_be_zero else default / RANGE_FACTOR, default * RANGE_FACTOR)


def check_parameter_range(name: str, value: float, option: str = "--set") -> float:
    """``value`` if it is inside the physical range of ``name`` (see :func:`parameter_range`)."""
    bounds = parameter_range(name)
    if bounds is not None and not bounds[0] <= value <= bounds[1]:
        raise ConfigError(
            f"{option} {name}={value:g}: outside the physical range [{bounds[0]:g}, {bounds[1]:g}] of this parameter"
        )
    return value


def check_parameter_ranges(values: Mapping[str, float], option: str = "--set") -> dict[str, float]:
    """Every ``name=value`` checked with :func:`check_parameter_range`; returns them unchanged."""
    return {name: check_parameter_range(name, value, option) for name, value in values.items()}
