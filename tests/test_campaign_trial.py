"""Trial records from real dry-runs: latency, false triggers and missed junctions vs ground truth."""

from __future__ import annotations

from pathlib import Path

import pytest

from airo_mission.campaign.sweep import apply_parameter
from airo_mission.campaign.trial import TrialTask, record_from_run, run_task, tee_order
from airo_mission.engine.session import execute
from airo_mission.mission.loader import load_mission

MISSIONS = Path(__file__).resolve().parent.parent / "missions"


@pytest.fixture(scope="module")
def course_a():
    return load_mission(MISSIONS / "course-A.yaml")


def _run(loaded, seed: int):
    result = execute(loaded, backend_name="sim", seed=seed, record=False)
    tees = tee_order(loaded)
    return result, record_from_run(result.summary, result.ground_truth, result.events, tees=tees)


def test_paper_detector_gives_latencies_after_the_true_contact_loss(course_a) -> None:
    for seed in range(3):
        result, rec = _run(course_a, seed)
        losses = result.ground_truth["contact_losses"]
        assert losses, "course A's head must lose contact at the junction"
        attempts = sum(o.attempts for o in rec.tbranches)
        assert len(rec.latencies_s) + rec.false_triggers + rec.undetected_junctions <= attempts
        for latency in rec.latencies_s:
            assert 0.0 <= latency < 1.0
        if rec.tbranches[0].first_attempt:
            first = result.summary["steps"][1]["detections"][0]
            assert rec.latencies_s[0] == pytest.approx(first["t_s"] - losses[0]["t_s"])


def test_threshold_below_the_noise_gives_false_triggers(course_a) -> None:
    twitchy = apply_parameter(course_a, "threshold_deg", 0.2)
    result, rec = _run(twitchy, 1)
    assert rec.false_triggers >= 1
    loss_m = min((x["distance_m"] for x in result.ground_truth["contact_losses"]), default=1e9)
    dets = [d for s in result.summary["steps"] for d in s.get("detections", [])]
    assert sum(1 for d in dets if d["distance_m"] < loss_m) >= rec.false_triggers


def test_threshold_above_any_signal_misses_the_junction(course_a) -> None:
    deaf = apply_parameter(course_a, "threshold_deg", 20.0)
    result, rec = _run(deaf, 2)
    assert result.summary["result"] != "completed"
    assert rec.latencies_s == () and rec.false_triggers == 0
    assert rec.undetected_junctions == len(result.ground_truth["contact_losses"]) >= 1
    assert not rec.tbranches[0].passed


def test_run_task_keeps_trial_order_and_seeds(course_a) -> None:
    task = TrialTask(3, course_a, ((0, 11), (1, 12), (2, 11)))
    recs = run_task(task)
    assert [(r.mission_index, r.trial_index, r.seed) for r in recs] == [(3, 0, 11), (3, 1, 12), (3, 2, 11)]
    # Same seed, same trial: the simulator is deterministic.
    assert recs[0].latencies_s == recs[2].latencies_s and recs[0].result == recs[2].result
