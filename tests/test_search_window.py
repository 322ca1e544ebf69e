"""The T-branch search window (engine/search_window.py): it covers the odometry's uncertainty and never repeats.

Which bug fails it: a window counted from the mapped edge by ``search_m``
alone (ends before a junction 0.6 m beyond at 40 m), a retry that searches
the window before again, a retry that ignores where the failed attempt
triggered, a start that reaches back past the bend before the tee.
"""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from airo_mission.engine.search_window import (
    DETECTION_REACH_M,
    REAPPROACH_M,
    ApproachSearch,
    first_window,
    retry_window,
    run_start_m,
    widen_step_m,
)
from airo_mission.mission.chainage import lay_out, odometry_tolerance_m
from airo_mission.mission.loader import load_pipe

LONG_MAIN = "missions/pipes/long-main.yaml"


def test_first_window_covers_the_tolerance_at_40_m() -> None:
    w = first_window(39.944, 39.944, 0.5)
    tol = odometry_tolerance_m(39.944)
    assert tol == pytest.approx(0.819, abs=1e-3)
    assert w.start_m == pytest.approx(39.944 - tol) and w.end_m == pytest.approx(39.944 + tol + DETECTION_REACH_M)
    assert w.backoff_to_m == pytest.approx(w.start_m - REAPPROACH_M)


def test_short_routes_keep_search_m() -> None:
    w = first_window(0.5, 0.5, 0.5)  # course D: the tolerance (3 cm) is well inside search_m
    assert w.end_m == pytest.approx(1.0) and w.start_m == pytest.approx(0.5 - 0.03)


def test_a_miss_widens_both_sides() -> None:
    w0 = first_window(39.944, 39.944, 0.5)
    w1 = retry_window(w0, 0.5, extra_driven_m=3.0)
    step = widen_step_m(w1.tolerance_m)
    assert w1.start_m == pytest.approx(w0.start_m - step) and w1.end_m == pytest.approx(w0.end_m + step)
    assert w1.tolerance_m > w0.tolerance_m  # the back-offs drove further: more drift possible


def test_a_trigger_moves_the_window_onto_it() -> None:
    w0 = first_window(0.5, 0.5, 0.5)
    w1 = retry_window(w0, 0.5, trigger_m=1.3)  # the failed attempt triggered beyond the window's end
    assert w1.anchor_m == 1.3 and w1.end_m >= 1.3 + 0.5 and w1.start_m <= w0.start_m


def test_the_floor_holds_the_start() -> None:
    w0 = first_window(39.944, 39.944, 0.5, floor_m=39.5)
    assert w0.start_m == pytest.approx(39.5 + REAPPROACH_M)
    w = w0
    for _ in range(5):
        w = retry_window(w, 0.5, floor_m=39.5)
        assert w.backoff_to_m >= 39.5 - 1e-9


@given(edge=st.floats(0.1, 100), search=st.floats(0.01, 5), n=st.integers(1, 6),
       triggers=st.lists(st.one_of(st.none(), st.floats(-1, 5)), min_size=6, max_size=6),
       floor=st.one_of(st.just(float("-inf")), st.floats(0, 0.09)))
def test_never_the_same_window_again(edge: float, search: float, n: int, triggers: list[float | None],
                                     floor: float) -> None:
    w = first_window(edge, edge, search, floor_m=floor * edge)
    assert w.start_m <= edge <= w.end_m - search + 1e-9
    seen = [w]
    for k in range(n):
        t = triggers[k]
        w = retry_window(w, search, trigger_m=None if t is None else edge + t, extra_driven_m=k + 1.0,
                         floor_m=floor * edge)
        assert not any(w.same_as(old) for old in seen)
        assert w.end_m > w.start_m
        seen.append(w)


def test_run_start_is_the_end_of_the_bend_before_the_tee() -> None:
    pipe = load_pipe(LONG_MAIN)
    spans = lay_out(pipe)
    tees = [s for s in spans if s.kind == "tee"]
    bend = next(s for s in spans if s.kind == "bend")
    assert run_start_m(spans, tees[0]) == 0.0
    assert run_start_m(spans, tees[1]) == pytest.approx(tees[0].end_m)
    assert run_start_m(spans, tees[2]) == pytest.approx(bend.end_m)


def test_approach_search_backs_up_when_the_step_starts_inside_the_window() -> None:
    s = ApproachSearch(39.944, 32.47, 0.5)
    end = s.begin(39.75, 0.0, retry=False)  # the straight before ended 0.2 m short of the mapped edge
    assert end == pytest.approx(39.944 + odometry_tolerance_m(39.944) + DETECTION_REACH_M)
    assert s.reposition_m == pytest.approx(39.944 - odometry_tolerance_m(39.944) - REAPPROACH_M)
    assert s.backing_up(39.5) and not s.backing_up(39.0) and s.reposition_m is None
    s.trigger_m = 40.2
    back = s.failed(40.3, False, 1.0, 0.0)  # the traverse failed after a trigger at 40.2
    assert s.window is not None and s.window.anchor_m == 40.2 and back <= 39.944 - odometry_tolerance_m(39.944)
    assert s.begin(back, 0.0, retry=True) == s.window.end_m and s.reposition_m is None
    short = ApproachSearch(0.5, 0.0, 0.5)
    assert short.begin(0.25, 0.0, retry=False) == pytest.approx(1.0) and short.reposition_m is None
