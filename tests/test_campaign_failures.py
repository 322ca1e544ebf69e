"""Campaign failures by cause, failing trials with the seed that reproduces each, the table legend (issue 16)."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import pytest

from airo_mission.campaign.report import COLUMNS, LEGEND
from airo_mission.campaign.trial import FAILURE_CAUSES, failure_cause
from airo_mission.cli import main

MISSIONS = Path(__file__).resolve().parent.parent / "missions"
COURSE_H = MISSIONS / "course-H.yaml"  # a few % of its missions fail all five attempts (late or traction)


@pytest.fixture(scope="module")
def campaign_doc() -> dict:
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = main(["campaign", str(COURSE_H), "--trials", "20", "--seed", "9", "--jobs", "1", "--json"])
    assert code == 0
    return json.loads(out.getvalue())


def test_failures_are_broken_down_by_cause_and_add_up(campaign_doc: dict) -> None:
    m = campaign_doc["missions"][0]
    assert list(m["failures"]) == list(FAILURE_CAUSES)
    failed = m["trials_finished"] - m["results"].get("completed", 0)
    assert failed > 0, "course-H should fail some trials; pick another seed if the simulator changed"
    assert sum(m["failures"].values()) == failed == len(m["failing_trials"])
    for f in m["failing_trials"]:
        assert f["cause"] in FAILURE_CAUSES and f["result"] != "completed"
        assert m["failures"][f["cause"]] > 0


def test_dry_run_with_a_listed_seed_reproduces_that_trial(
    campaign_doc: dict, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    m = campaign_doc["missions"][0]
    for f in m["failing_trials"][:2]:
        argv = shlex.split(f["reproduce"])
        assert argv[:2] == ["airo-mission", "dry-run"] and argv[argv.index("--seed") + 1] == str(f["seed"])
        code = main([*argv[1:], "--out", str(tmp_path / f"t{f['trial']}"), "--json"])
        summary = json.loads(capsys.readouterr().out)
        assert code != 0
        assert (summary["result"], summary["reason"], summary["seed"]) == (f["result"], f["reason"], f["seed"])


def test_the_table_lists_causes_failing_seeds_and_explains_its_columns(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["campaign", str(COURSE_H), "--trials", "20", "--seed", "9", "--jobs", "1"]) == 0
    table = capsys.readouterr().out
    assert "failures by cause:" in table and "reproduce: airo-mission dry-run" in table
    assert LEGEND in table
    header = table.splitlines()[1]
    for short, _ in COLUMNS:  # every column of the header is explained, in the printout and in the docs
        assert short in header and f"  {short:<11} = " in LEGEND, short
    docs = (Path(__file__).resolve().parent.parent / "docs" / "campaigns.md").read_text()
    for short, _ in COLUMNS:
        assert f"| `{short}` |" in docs, short


@pytest.mark.parametrize(
    ("summary", "truth", "cause"),
    [
        ({"result": "completed"}, {}, None),
        ({"result": "faulted", "reason": "stale_sensor: ..."}, {}, "fault"),
        ({"result": "aborted", "reason": "step 1 (tbranch): retries exhausted after 2 attempt(s); "
          "last: missed_junction: no trigger"}, {"traverses": [{"passed": False, "reason": "late"}]}, "missed_junction"),
        ({"result": "aborted", "reason": "step 1 (tbranch): retries exhausted after 3 attempt(s); "
          "last: traverse_stalled: no odometry"}, {"traverses": [{"passed": False, "reason": "late"}]}, "late_trigger"),
        ({"result": "aborted", "reason": "step 1 (tbranch): joint_overload: |tau3|"},
         {"traverses": [{"passed": False, "reason": "traction"}]}, "traction"),
        ({"result": "aborted", "reason": "step 1 (tbranch): tracking_error: x"},
         {"traverses": [{"passed": False, "reason": "false_trigger"}]}, "false_trigger"),
        ({"result": "aborted", "reason": "step 1 (tbranch): retries exhausted after 5 attempt(s); "
          "last: traverse_stalled: no odometry"}, {"traverses": [{"passed": False, "reason": "tracking"}]}, "tracking"),
        ({"result": "aborted", "reason": "step 1 (tbranch): attempt_timeout: 10.1 s since the trigger"},
         {"traverses": [{"passed": True, "reason": "passed"}]}, "timeout"),
        ({"result": "aborted", "reason": "step 0 (straight): stalled: no odometry progress"}, {}, "stall"),
    ],
)
def test_failure_cause_rules(summary: dict, truth: dict, cause: str | None) -> None:
    assert failure_cause(summary, truth) == cause


def test_reproduce_carries_the_campaigns_detector_and_set(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    extra = ["--detector", "sea_torque", "--set", "wheel_wall_friction_coefficient=0.45"]
    assert main(["campaign", str(COURSE_H), "--trials", "8", "--seed", "2", "--jobs", "1", "--json", *extra]) == 0
    failing = json.loads(capsys.readouterr().out)["missions"][0]["failing_trials"]
    assert failing, "expected a failing trial with low wall friction; pick another seed if the simulator changed"
    f = failing[0]
    argv = shlex.split(f["reproduce"])
    assert argv[-4:] == extra
    assert main([*argv[1:], "--out", str(tmp_path / "r"), "--json"]) == 1
    summary = json.loads(capsys.readouterr().out)
    assert (summary["result"], summary["reason"]) == (f["result"], f["reason"])
