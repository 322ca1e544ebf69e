"""Time to load and check a typical mission file, with error positions.

Prints one JSON document: median (and p90) milliseconds per load of a valid
example mission (schema, robot checks, pipe feasibility) and of an invalid one
(several errors, each positioned), plus the YAML parse alone and a 1 KB alias
bomb. Target: under 5 ms per typical file.
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

from airo_mission.errors import MissionFileError
from airo_mission.mission.loader import check_file, load_mission
from airo_mission.mission.safe_yaml import parse_yaml

REPO = Path(__file__).resolve().parent.parent
VALID = REPO / "missions" / "inspection-route.yaml"
INVALID = REPO / "tests" / "data" / "invalid" / "unknown-key.yaml"
BOMB = REPO / "tests" / "data" / "invalid" / "alias-bomb.yaml"
TARGET_MS = 5.0


def _time(fn: Callable[[], object], n: int) -> dict[str, float]:
    for _ in range(min(20, n)):
        fn()
    samples = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        samples.append((time.perf_counter() - t0) * 1000.0)
    samples.sort()
    return {
        "median_ms": round(statistics.median(samples), 4),
        "p90_ms": round(samples[int(0.9 * (len(samples) - 1))], 4),
        "loads": n,
    }


def _load_invalid() -> None:
    try:
        load_mission(INVALID)
    except MissionFileError as exc:
        assert exc.errors[0].line > 0


def _load_bomb() -> None:
    try:
        load_mission(BOMB)
    except MissionFileError:
        return
    raise AssertionError("the alias bomb loaded")


def main() -> int:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 300
    text = VALID.read_text(encoding="utf-8")
    valid = _time(lambda: load_mission(VALID), n)
    invalid = _time(_load_invalid, n)
    doc = {
        "benchmark": "mission_load",
        "valid_file": str(VALID.relative_to(REPO)),
        "valid_bytes": len(text.encode()),
        "invalid_file": str(INVALID.relative_to(REPO)),
        "invalid_errors": len(check_file(INVALID)),
        "valid": valid,
        "invalid": invalid,
        "parse_only": _time(lambda: parse_yaml(text, "x"), n),
        "alias_bomb_1kb": _time(_load_bomb, max(n // 10, 5)),
        "target_ms": TARGET_MS,
        "meets_target": valid["median_ms"] < TARGET_MS and invalid["median_ms"] < TARGET_MS,
    }
    print(json.dumps(doc, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
