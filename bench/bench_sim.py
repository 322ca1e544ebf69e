"""Benchmark of the simulator backend and the contact-loss solver; prints one JSON document.

* ``sim_s_per_wall_s`` — simulated seconds per wall second for a 60 s run of
  the backend alone (no engine) on a straight pipe with one T-branch: torque
  control at 0.05 m/s, the switch to angle control 0.1 s after the head's
  contact loss, the cosine trajectory, then torque control again. Target ≥ 2000.
* ``transient_speedup_vs_euler`` — the exact (closed-form) contact-loss
  solver against the paper's plain Euler loop at 1e-4 s, both producing n3
  over 1 s, timed in the same process; ``max_abs_diff_n`` is their largest
  difference (both within 0.02 N of each other: equal accuracy).

Usage: ``python bench/bench_sim.py [--repeat N]``
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from airo_mission.backends.base import Command, Mode
from airo_mission.backends.sim.backend import SimBackend
from airo_mission.backends.sim.contact_loss import ContactLossInputs, ContactLossModel, euler_n3
from airo_mission.control.trajectory import cosine_angle_deg
from airo_mission.mission.model import SimOptions
from airo_mission.mission.pipe import PipeNetwork
from airo_mission.robot.params import RobotParams

PIPE = PipeNetwork.model_validate(
    {
        "name": "bench straight + T",
        "inner_diameter_m": 0.104,
        "segments": [
            {"straight": {"length_m": 0.5}},
            {"tee": {"entry": "main", "exit": "branch", "exit_inclination_deg": 90}},
            {"straight": {"length_m": 5.0, "inclination_deg": 90}},
        ],
    }
)


def run_backend(sim_s: float = 60.0) -> tuple[float, dict]:
    b = SimBackend(PIPE, RobotParams(), SimOptions(seed=1))
    torque = Command(Mode.TORQUE, torque_nm=-1.0, wheel_speed_mps=0.05)
    ticks = int(round(sim_s / b.period_s))
    t0 = time.perf_counter()
    b.open()
    switch_at: int | None = None
    for k in range(ticks):
        if switch_at is None:
            cmd = torque
            if b.plant.contact_losses and b.plant.contact_losses[0]["t_s"] + 0.1 <= k * b.period_s:
                switch_at = k
        if switch_at is not None:
            tt = (k - switch_at) * b.period_s
            cmd = (
                Command(Mode.ANGLE, angle_deg=cosine_angle_deg(tt, 35.0, 15.0, 1.6), wheel_speed_mps=0.05)
                if tt < 2 * np.pi / 1.6
                else torque
            )
        b.send(cmd)
        b.read()
    wall = time.perf_counter() - t0
    gt = b.ground_truth()
    b.close()
    return wall, gt


def time_transient(repeat: int) -> dict:
    robot = RobotParams()
    ts = np.arange(0.0, 1.0 + 5e-4, 1e-3)
    exact_times, euler_times = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        model = ContactLossModel(robot, ContactLossInputs())
        exact = model.n3(ts)
        exact_times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        euler_end = euler_n3(model, 1.0, 1e-4)
        euler_times.append(time.perf_counter() - t0)
    checks = [abs(float(model.n3(t)) - euler_n3(model, t, 1e-4)) for t in (0.05, 0.2, 0.5, 1.0)]
    return {
        "transient_speedup_vs_euler": statistics.median(euler_times) / statistics.median(exact_times),
        "transient_exact_ms": 1e3 * statistics.median(exact_times),
        "transient_euler_ms": 1e3 * statistics.median(euler_times),
        "max_abs_diff_n": max(checks + [abs(float(exact[-1]) - euler_end)]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    walls = []
    gt: dict = {}
    for _ in range(args.repeat):
        wall, gt = run_backend()
        walls.append(wall)
    wall = statistics.median(walls)
    doc = {
        "sim_s_per_wall_s": 60.0 / wall,
        "sim_s_per_wall_s_best": 60.0 / min(walls),
        "us_per_tick": 1e6 * wall / 1200,
        "run_passed_tee": bool(gt.get("traverses") and gt["traverses"][0]["passed"]),
        **time_transient(args.repeat),
    }
    print(json.dumps(doc))


if __name__ == "__main__":
    main()
