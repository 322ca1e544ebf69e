"""Run directories for the observation and report tests: real dry-runs on the simulator."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from airo_mission.cli import main

REPO = Path(__file__).resolve().parent.parent
MISSIONS = REPO / "missions"
INSPECTION_ROUTE = MISSIONS / "inspection-route.yaml"
COURSE_D = MISSIONS / "course-D.yaml"
#: course-D with this seed fails attempts 1 and 2 at the tee (joint overload) and passes on 3 (seed 4 before the
#: release over the edge was derived)
COURSE_D_FAILING_SEED = 5
OPERATOR = "Ann O'Hara <crew 2>"


def dry_run(out: Path, mission: Path, *extra: str) -> Path:
    code = main(["dry-run", str(mission), "--out", str(out), *extra])
    assert code == 0, f"dry-run of {mission.name} exited {code}"
    return out


def events(run_dir: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()]
