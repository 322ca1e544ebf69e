"""Trajectory feasibility (issue 28, item 5): a bend too small for the turn fails, and validate refuses it.

Which bug makes these fail: the simulator passing a traverse whose
trajectory never brings the front wheel pair into the exit leg (the old
behaviour: tune picked α 21°, β 10°), a check that also refuses the paper's
own 50°, or validate accepting such a mission without the reason.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest
from sim_helpers import FORWARD, angle_trajectory, backend, drive, ticks_to_contact_loss

from airo_mission.robot.params import RobotParams
from airo_mission.robot.turn_path import (
    front_pair_clearance_m,
    required_bend_deg,
    trajectory_problem,
)

ROOT = Path(__file__).resolve().parent.parent


def test_required_bend_from_the_geometry() -> None:
    r = RobotParams()
    need = required_bend_deg(r, 0.104)
    # asin((Dp/2 + Rw − Hs/2)/L3) − asin(Hs/L2), Hs = W − 2Rw = 16 mm
    assert need == pytest.approx(math.degrees(math.asin(0.074 / 0.1) - math.asin(0.016 / 0.1)), abs=1e-9)
    assert 35.0 < need < 50.0  # below the paper's 50°, above tune's old 31°
    assert front_pair_clearance_m(need, r, 0.104) == pytest.approx(0.0, abs=1e-12)
    assert front_pair_clearance_m(50.0, r, 0.104) > 0.0 > front_pair_clearance_m(31.0, r, 0.104)
    assert required_bend_deg(r, 0.127) > need  # a wider pipe needs more bend
    assert required_bend_deg(r, 0.5) == math.inf


def test_trajectory_problem_names_the_reason() -> None:
    r = RobotParams()
    assert trajectory_problem(35.0, 15.0, r) is None
    text = trajectory_problem(21.0, 10.0, r)
    assert text is not None and "31°" in text and "38.5°" in text and "alpha_deg" in text
    assert "too short" in (trajectory_problem(35.0, 15.0, r, 0.5) or "")


@pytest.mark.parametrize(("alpha", "beta", "reason"), [(21.0, 10.0, "infeasible"), (35.0, 15.0, "passed")])
def test_small_bend_fails_in_the_simulator(alpha: float, beta: float, reason: str) -> None:
    b = backend("D")
    drive(b, FORWARD, ticks_to_contact_loss(b) + 2)
    angle_trajectory(b, 80, omega=1.6, alpha=alpha, beta=beta)
    tr = b.ground_truth()["traverses"][-1]
    assert tr["reason"] == reason and tr["passed"] is (reason == "passed")
    assert b.plant.jammed is (reason == "infeasible")


def test_validate_refuses_a_trajectory_that_cannot_turn(tmp_path: Path) -> None:
    text = (ROOT / "missions" / "course-D.yaml").read_text(encoding="utf-8")
    bad = text.replace("alpha_deg: 35, beta_deg: 15, omega_rad_s: 1.6", "alpha_deg: 21, beta_deg: 10, omega_rad_s: 3.47")
    assert bad != text
    path = tmp_path / "course-D-small.yaml"
    path.write_text(bad.replace("pipe: courses/D", "pipe: courses/D"), encoding="utf-8")
    proc = subprocess.run([sys.executable, "-c", "import sys; from airo_mission.cli import main; sys.exit(main())", "validate", str(path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "steps.1.tbranch.trajectory" in proc.stderr + proc.stdout
    assert "below the 38.5°" in proc.stderr + proc.stdout
    assert "Traceback" not in proc.stderr
