"""bench/bench_map_aware.py's pieces: the rewritten course missions and the per-cause counts."""

from __future__ import annotations

from bench_helpers import load_bench

from airo_mission.mission.loader import load_mission_text

bench = load_bench("bench_map_aware")


def test_the_course_missions_get_the_map_aware_fields_and_stay_valid() -> None:
    text = bench.map_aware_text("D", 0.1, 0.025, 0.01, "sea_torque")
    p = load_mission_text(text, "<D>").mission.steps[1].tbranch  # type: ignore[union-attr]
    assert (p.arm_window_m, p.approach_speed_mps, p.false_trigger_budget) == (0.1, 0.025, 0.01)
    assert list(p.detector) == ["sea_torque"]
    plain = load_mission_text(bench.map_aware_text("H", 0.2, None, None, None), "<H>")
    q = plain.mission.steps[1].tbranch  # type: ignore[union-attr]
    assert (q.arm_window_m, q.approach_speed_mps, q.false_trigger_budget) == (0.2, None, None)


def test_summarise_counts_first_attempts_and_every_attempt_by_cause() -> None:
    trials = [
        {"completed": True, "causes": ["passed"], "sim_time_s": 20.0},
        {"completed": True, "causes": ["late", "traction", "passed"], "sim_time_s": 40.0},
        {"completed": False, "causes": ["false_trigger", "missed"], "sim_time_s": 30.0},
        {"completed": True, "causes": ["traction", "passed"], "sim_time_s": 30.0},
    ]
    s = bench.summarise(trials)
    assert s["first_attempt"]["rate"] == 0.25
    assert s["first_attempt"]["by_cause"] == {"passed": 1, "late": 1, "false_trigger": 1, "traction": 1}
    assert s["approaches"] == 8
    assert s["late_per_attempt"] == 0.125 and s["false_triggers_per_approach"] == 0.125
    assert s["mission_success"]["rate"] == 0.75 and s["mean_sim_time_s"] == 30.0
