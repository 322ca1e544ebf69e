"""The swept turn model's late limit, noise-free: the last switch that still takes the branch; prints JSON.

For each course, the simulator (profile ``--robot``, default ``airo-5.2-swept``,
no noise, no slip) drives at 0.05 m/s to the tee's edge and on under torque
control for ``k`` more ticks, then runs the course's eq. (17) trajectory;
``k`` steps by ``--step-ticks``. Reported: the last switch past the edge that
passed, the first that was late (docs/simulator.md, "The swept turn model"),
and both as time after the sphere leaves the edge.

Usage: ``python bench/bench_swept_deadline.py [--courses BDH] [--robot airo-5.2-swept] [--step-ticks 2]``
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from sim_helpers import FORWARD, angle_trajectory, backend, drive, ticks_to_contact_loss  # noqa: E402

from airo_mission.errors import AiroMissionError  # noqa: E402
from airo_mission.mission.loader import load_mission  # noqa: E402
from airo_mission.robot.params import robot_profile  # noqa: E402

SPEED_MPS = 0.05
MAX_EXTRA_TICKS = 200


def last_in_time(course: str, robot: Any, step_ticks: int) -> dict[str, Any]:
    mission = load_mission(ROOT / "missions" / f"course-{course}.yaml")
    omega = next(s.tbranch.trajectory.omega_rad_s for s in mission.mission.steps if hasattr(s, "tbranch"))
    last: dict[str, Any] | None = None
    release_m = None
    for extra in range(0, MAX_EXTRA_TICKS, step_ticks):
        b = backend(course, robot=robot)
        tee = next(sp for sp in b.plant.spans if sp.kind == "tee")
        release_m = tee.cond.release_travel_m if tee.cond is not None else None
        drive(b, FORWARD, ticks_to_contact_loss(b) + extra)
        angle_trajectory(b, 80, omega=omega, speed=SPEED_MPS)
        tr = b.ground_truth()["traverses"][-1]
        if tr["reason"] != "passed":
            first = {"reason": tr["reason"], "switch_past_edge_mm": 1e3 * float(tr["switch_distance_past_loss_m"])}
            break
        last = {"switch_past_edge_mm": 1e3 * float(tr["switch_distance_past_loss_m"])}
    else:
        first = None
    out: dict[str, Any] = {"omega_rad_s": omega, "release_mm": None if release_m is None else 1e3 * release_m,
                           "last_passed": last, "first_failed": first}
    if last is not None and release_m is not None:
        last["s_after_release"] = (last["switch_past_edge_mm"] / 1e3 - release_m) / SPEED_MPS
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--courses", default="BDH")
    p.add_argument("--robot", default="airo-5.2-swept")
    p.add_argument("--step-ticks", type=int, default=2)
    args = p.parse_args(argv)
    if args.step_ticks <= 0 or any(c not in "ABCDEFGHIJ" for c in args.courses.upper()):
        print("error: --step-ticks must be positive and --courses letters of A-J", file=sys.stderr)
        return 2
    try:
        robot = robot_profile(args.robot)
    except AiroMissionError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    doc = {"robot": args.robot, "speed_mps": SPEED_MPS, "step_ticks": args.step_ticks,
           "courses": {c: last_in_time(c, robot, args.step_ticks) for c in args.courses.upper()}}
    print(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
