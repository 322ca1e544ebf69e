"""The T-branch detector takes each sensor reading once: a repeated JointState is not a new sample.

Over CAN a host tick that finds no new JointState (a lost frame, a late one
on a loaded machine) reads the last one again: the same sequence number and
frame time. Fed to the moving average again, that reading counted twice and
moved the trigger by a tick (docs/can-protocol.md, "Timing, resolution and
the traverse torque"). Here, on python-can's virtual bus against the robot
emulator, a tenth of the JointState frames are lost: every approach tick
that repeats the previous frame time must leave the detector's statistic as
it was, and the T-branch still completes.
"""

from __future__ import annotations

import math
from pathlib import Path

from can_helpers import COURSE_A_QUICK, run_sil, write_mission

from airo_mission.backends.can.faults import FaultPlan
from airo_mission.backends.can.protocol import JOINT_ID
from airo_mission.telemetry.rows import COLUMNS


def test_a_repeated_joint_state_is_not_fed_to_the_detector_again(tmp_path: Path) -> None:
    loaded = write_mission(tmp_path, COURSE_A_QUICK)
    lossy = FaultPlan(drop_rate=0.1, ids=frozenset({JOINT_ID}), seed=5)
    result, backend = run_sil(loaded, tmp_path / "run", host_faults=lossy)
    assert result.result == "completed", result.summary["reason"]
    assert backend.link_stats()["lost_frames"] > 0
    lines = (tmp_path / "run" / "telemetry.csv").read_text(encoding="utf-8").splitlines()
    i_t, i_state, i_stat = COLUMNS.index("t_s"), COLUMNS.index("state"), COLUMNS.index("detector_statistic")
    rows = [line.split(",") for line in lines[1:]]
    repeats = [(a, b) for a, b in zip(rows, rows[1:], strict=False)
               if a[i_t] == b[i_t] and a[i_state] == b[i_state] == "step1_approach"
               and not math.isnan(float(a[i_stat]))]
    assert repeats, "the lost frames fell outside the armed approach: no repeated reading to check"
    assert [(a[i_t], a[i_stat], b[i_stat]) for a, b in repeats if a[i_stat] != b[i_stat]] == []
