"""Numbers typed on the command line: ``--set NAME=VALUE`` and ``--sweep NAME=V1,V2,...``.

One parser for every option that takes numbers, so each gives the same clear
message for a missing ``=``, a non-number, NaN or infinity.
"""

from __future__ import annotations

import math

from airo_mission.errors import ConfigError

__all__ = ["parse_finite", "split_assignment", "parse_number_list"]


def parse_finite(text: str, what: str) -> float:
    """``text`` as a finite float; ``what`` names the option in the error (``--set K``)."""
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"{what}: '{text.strip()}' is not a number") from None
    if not math.isfinite(value):
        raise ConfigError(f"{what}: values must be finite, got '{text.strip()}'")
    return value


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
