"""An operator's retry during or after a T-branch traverse backs the robot out of the branch and tries again.

The retry is deferred to the trajectory's end (engine/preemption.py: backing
out of the side opening under angle control over-torques the joint), so the
head is in the exit leg when the back-off starts. Reversing, the articulated
body retraces its path into the entry leg, and the next approach meets the
same contact loss (backends/sim/plant.py ``_backed_out``). On main 848458d
the simulator kept the tee "done" behind the robot: every later attempt drove
past the junction without a contact loss (``missed_junction`` four times) and
the mission ended aborted, on every course.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from airo_mission.engine.operator import parse_command
from airo_mission.engine.operator_script import OperatorScript, ScriptEntry
from airo_mission.engine.session import execute
from airo_mission.engine.view import fold
from airo_mission.mission.loader import load_mission

REPO = Path(__file__).resolve().parent.parent


def _retry_at(at_s: float) -> OperatorScript:
    return OperatorScript([(ScriptEntry(at_s=at_s, command="retry"), parse_command("retry", {}, "script"))])


def _phase_start_s(events: list[dict], phase: str) -> float:
    return next(e["t_s"] for e in events if e["event"] == "phase_entered" and e.get("phase") == phase)


@pytest.mark.parametrize("when", ["traverse", "settle"])
@pytest.mark.parametrize("mission", ["course-D", "inspection-route"])
def test_a_retry_in_the_traverse_or_settle_is_followed_by_a_new_contact_loss(mission: str, when: str) -> None:
    loaded = load_mission(REPO / "missions" / f"{mission}.yaml")
    base = execute(loaded, record=False)
    assert base.summary["result"] == "completed"
    at_s = _phase_start_s(base.events, when) + 0.4 - base.events[0]["t_s"]
    result = execute(loaded, record=False, operator_script=_retry_at(at_s))
    view = fold(result.events)
    retried = [a for a in view.attempts if a.failure is not None and "operator" in str(a.failure)]
    assert retried, "the retry was taken"
    assert not [e for e in result.events if e["event"] == "missed_junction"], \
        [e["reason"] for e in result.events if e["event"] == "missed_junction"]
    # the attempt after the operator's retry saw the junction again (a detection), and the mission went on
    detections = [e for e in result.events if e["event"] == "detection"]
    assert len(detections) >= 2
    assert result.summary["result"] == "completed", result.summary["reason"]
