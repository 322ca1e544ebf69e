"""Fuzz target: the command line's values, ``--detector NAME[:k=v,...]``, ``--set NAME=VALUE``, ``--sweep``, ``--seed``.

Any bytes in: the first byte picks the option, the rest (UTF-8, undecodable
bytes kept as surrogates, as the OS hands argv to Python) is its value.
Only the project's own :class:`~airo_mission.errors.AiroMissionError` may
come out, and what is accepted must be what the option promises: finite
numbers, no repeated detector key, a seed in [0, 2**63), a robot parameter
inside its physical range. ``python fuzz/fuzz_cli_values.py tests/data/fuzz/cli_values/``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _harness  # noqa: E402

with _harness.instrumented(__name__):
    from airo_mission.campaign.sweep import parse_sweep
    from airo_mission.errors import AiroMissionError
    from airo_mission.parameter_ranges import check_parameter_ranges, parameter_range
    from airo_mission.robot.params import parse_set_options
    from airo_mission.values import (
        MAX_SEED,
        parse_detector,
        parse_seed,
    )


def _finite(value: object) -> bool:
    return not isinstance(value, float) or math.isfinite(value)


def _in_range(name: str, value: float) -> bool:
    bounds = parameter_range(name)
    return bounds is None or bounds[0] <= value <= bounds[1]


def test_one_input(data: bytes) -> None:
    if not data:
        return
    mode, text = data[0] % 4, data[1:].decode("utf-8", "surrogateescape")
    try:
        if mode == 0:
            spec = parse_detector(text)
            (name, params), = spec.items()
            assert name.strip() and all(_finite(v) for v in params.values())
        elif mode == 1:
            values = check_parameter_ranges(parse_set_options([text]))
            assert all(math.isfinite(v) and _in_range(k, v) for k, v in values.items())
        elif mode == 2:
            sweep = parse_sweep(text)
            assert sweep.values and all(math.isfinite(v) and _in_range(sweep.name, v) for v in sweep.values)
        else:
            assert 0 <= parse_seed(text) < MAX_SEED
    except AiroMissionError:
        pass


if __name__ == "__main__":
    _harness.main("cli_values", test_one_input)
