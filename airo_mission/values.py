"""Values typed on the command line: ``--set NAME=VALUE``, ``--sweep NAME=V1,V2,...``, ``--detector``.

One parser for every option that takes numbers, so each gives the same clear
message for a missing ``=``, a non-number, NaN or infinity; and one for the
``--detector NAME[:k=v,...]`` of ``dry-run``, ``campaign`` and ``replay``.
"""

from __future__ import annotations

import math
from typing import Any

from airo_mission.errors import ConfigError

__all__ = ["parse_finite", "split_assignment", "parse_number_list", "parse_detector"]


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


def _scalar(text: str) -> Any:
    """``true``/``false`` → bool, ``10`` → int, ``0.8`` → float, anything else stays text."""
    lowered = text.strip().lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text.strip()


def parse_detector(spec: str) -> dict[str, dict[str, Any]]:
    """``moving_average:threshold_deg=0.8,min_samples=10`` → ``{name: {param: value}}``.

    The name and parameters are checked later, by the registry and the
    detector's own model, with the same messages as in a mission file.
    """
    name, _, params = spec.partition(":")
    name = name.strip()
    if not name:
        raise ConfigError(f"--detector expects NAME[:k=v,...], got '{spec}'")
    out: dict[str, Any] = {}
    for item in filter(None, (s.strip() for s in params.split(","))):
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--detector parameter expects k=v, got '{item}'")
        out[key.strip()] = _scalar(value)
    return {name: out}
