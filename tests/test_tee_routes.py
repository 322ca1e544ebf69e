"""Routes an inspector draws: tees passed straight along the main line, and retries that search the same junction."""  # noqa: E501

from __future__ import annotations

from pathlib import Path

import pytest

from airo_mission.engine.search_window import widen_step_m
from airo_mission.engine.session import execute
from airo_mission.mission.chainage import odometry_tolerance_m, tee_spans
from airo_mission.mission.loader import load_mission, load_mission_text

ROOT = Path(__file__).resolve().parent.parent
GAS_MAIN = ROOT / "missions" / "gas-main.yaml"


def test_a_mission_that_passes_two_tees_straight_and_turns_at_the_third_completes_on_95_of_100_seeds() -> None:
    loaded = load_mission(GAS_MAIN)
    results = [execute(loaded, backend_name="sim", seed=seed, record=False) for seed in range(100)]
    completed = sum(r.summary["result"] == "completed" for r in results)
    assert completed >= 95, f"{completed}/100"
    first = results[0]
    # the first two tees are passed by the map, with no bend: torque control throughout, no detection
    for step in first.summary["steps"][1:4:2]:
        assert step["kind"] == "tbranch" and step["result"] == "completed" and step["detections"] == []
    rows = [line.split(",") for line in first.telemetry_lines[1:]]
    before_third = [r for r in rows if r[1].startswith(("step1", "step2", "step3", "step4"))]
    assert {r[2] for r in before_third} == {"TORQUE"}
    # ... and the robot goes on along the main line past each: the third tee is found where the map has it
    tees = tee_spans(loaded.pipe)  # type: ignore[arg-type]
    passed = [e for e in first.events if e["event"] == "transition" and e["trigger"] == "junction_detected"]
    assert passed[0]["distance_m"] >= tees[0].end_m and passed[1]["distance_m"] >= tees[1].end_m
    (detection,) = first.summary["steps"][5]["detections"]
    assert abs(detection["distance_m"] - tees[2].start_m) < odometry_tolerance_m(tees[2].start_m) + 0.03


#: course B's tee entered from the main line (no wall in front): a detector that cannot trigger runs past the
#: branch; the back-off is shorter than the search window, which used to make every retry start further on
NEVER = """\
version: 1
name: creep
pipe: courses/B
backend:
  sim: {seed: %d}
steps:
  - straight: {distance_m: 0.25}
  - tbranch:
      exit: branch
      detector: {moving_average: {threshold_deg: 5.0, min_samples: 10}}
      search_m: 0.5
      retry: {attempts: 4, backoff_m: 0.2}
"""


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_retries_search_the_same_junction_with_a_wider_window_each_time(seed: int) -> None:
    """A retry that saw no trigger widens its window around the same junction (issue 26: never the same
    window again, engine/search_window.py), by one widening step a side per attempt; it never runs off
    down the main line, and every retry backs off to before the edge, though the back-off (0.2 m) is
    shorter than the window."""
    loaded = load_mission_text(NEVER % seed, "<creep>")
    (tee,) = tee_spans(loaded.pipe)  # type: ignore[arg-type]
    result = execute(loaded, record=False)
    assert result.summary["result"] == "aborted" and result.summary["steps"][1]["attempts"] == 4
    misses = [e for e in result.events if e["event"] == "missed_junction"]
    assert len(misses) == 4
    step_m = widen_step_m(odometry_tolerance_m(tee.start_m))
    ends = [e["distance_m"] for e in misses]
    assert ends[0] == pytest.approx(tee.start_m + 0.5, abs=0.003)
    for k, end in enumerate(ends):  # each attempt one widening step further than the one before, no more
        assert end == pytest.approx(ends[0] + k * step_m, abs=0.003)
    armed = [e for e in result.events if e["event"] == "detector_armed"]
    assert len(armed) == 4 and all(e["distance_m"] < tee.start_m for e in armed)
