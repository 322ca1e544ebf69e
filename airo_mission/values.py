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
