"""Where a T-branch approach to a mapped tee searches: a window that follows the odometry's uncertainty.

Odometry drifts from the pipe map's chainage by up to the loader's tolerance,
2 cm + 2 % of the distance driven (:func:`~airo_mission.mission.chainage.odometry_tolerance_m`;
0.82 m at 40 m, where the simulator's per-drive wheel slip of σ = 1 % puts the
junction ±0.4 m (1σ) from where the map says). A fixed ``search_m`` counted
from the mapped edge ends before the real junction after a long main, and a
retry that searches the same window again fails the same way (issue 26).

So, pure functions of numbers (no engine state, tested on their own):

- :func:`first_window`: the first approach searches from the mapped edge
  less the tolerance (where the robot backs up to first when it is already
  past that point: the junction may be behind it) to the mapped edge plus
  ``search_m``, or plus the tolerance and :data:`DETECTION_REACH_M` when that
  is further (the detector fires a few centimetres past the edge, after its
  samples of the opening);
- :func:`retry_window`: each retry re-anchors on what the failed attempt saw.
  A trigger (the traverse then failed) or a stall says where the junction
  is: the window moves to cover that point. No trigger up to the window's
  end says the junction lies outside it: the window widens on both sides by
  :func:`widen_step_m` (half the tolerance, at least half the reach). The
  result always differs from the window before (never the same window
  again), and its start never goes back past the straight run the tee is on
  (``floor_m``), so a back-off never reverses into the bend or tee before it.

Odometry values throughout (the mission's entry odometry plus chainage).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from airo_mission.mission.chainage import FeatureSpan, odometry_tolerance_m

__all__ = [
    "SearchWindow", "first_window", "retry_window", "widen_step_m", "run_start_m", "DETECTION_REACH_M",
    "REAPPROACH_M",
]

#: How far past the tee's edge the detector may fire: the head drops into the opening, then the
#: detector needs its samples (moving average, 10 samples at 20 Hz and 0.05 m/s: 2.5 cm), with margin.
DETECTION_REACH_M = 0.15
#: A re-approach starts this far before the window's start, so the detector has samples of plain pipe.
REAPPROACH_M = 0.05
#: Two windows closer than this are the same window.
_SAME_M = 1e-3


@dataclass(frozen=True, slots=True)
class SearchWindow:
    """The odometry range one approach searches: armed from ``start_m``, ``missed_junction`` at ``end_m``."""

    start_m: float
    end_m: float
    #: where the junction's edge is expected (the map's edge, then what an attempt saw)
    anchor_m: float
    #: the odometry tolerance the window was sized with
    tolerance_m: float

    @property
    def backoff_to_m(self) -> float:
        """Where a (re-)approach starts: before the window, so the detector sees plain pipe first."""
        return self.start_m - REAPPROACH_M

    def same_as(self, other: SearchWindow) -> bool:
        return abs(self.start_m - other.start_m) < _SAME_M and abs(self.end_m - other.end_m) < _SAME_M

    def as_event(self) -> dict[str, float]:
        return {"search_start_m": round(self.start_m, 4), "search_end_m": round(self.end_m, 4),
                "search_anchor_m": round(self.anchor_m, 4)}


def widen_step_m(tolerance_m: float) -> float:
    """How much a retry that saw nothing widens each side: half the tolerance, at least half the reach."""
    return max(tolerance_m, DETECTION_REACH_M) / 2.0


def _far_end(anchor_m: float, search_m: float, tolerance_m: float) -> float:
    return anchor_m + max(search_m, tolerance_m + DETECTION_REACH_M)


def first_window(edge_m: float, chainage_m: float, search_m: float, floor_m: float = float("-inf")) -> SearchWindow:
    """The first approach's window around ``edge_m`` (odometry of the mapped edge at ``chainage_m``)."""
    tol = odometry_tolerance_m(chainage_m)
    start = max(edge_m - tol, floor_m + REAPPROACH_M)
    return SearchWindow(start, _far_end(edge_m, search_m, tol), edge_m, tol)


def retry_window(
    previous: SearchWindow, search_m: float, *, trigger_m: float | None = None, stalled_m: float | None = None,
    extra_driven_m: float = 0.0, floor_m: float = float("-inf"),
) -> SearchWindow:
    """The next attempt's window after ``previous`` failed.

    ``trigger_m``: odometry of the failed attempt's trigger (its traverse failed
    after it), ``stalled_m``: where its approach stalled with no trigger;
    neither: it searched to ``previous.end_m`` and saw nothing.
    ``extra_driven_m``: distance driven since the window was sized (back-offs
    and re-approaches), which the odometry may have drifted over too.
    """
    tol = previous.tolerance_m + odometry_tolerance_m(extra_driven_m) - odometry_tolerance_m(0.0)
    seen = trigger_m if trigger_m is not None else stalled_m
    if seen is not None:  # the junction is about there: move the window onto it, keep what was searched
        local = odometry_tolerance_m(extra_driven_m)
        start = min(previous.start_m, seen - local - DETECTION_REACH_M)
        end = max(previous.end_m, _far_end(seen, search_m, local))
        anchor = seen
    else:  # nothing up to the end: the junction lies outside, on either side
        step = widen_step_m(tol)
        start, end, anchor = previous.start_m - step, previous.end_m + step, previous.anchor_m
    window = SearchWindow(max(start, floor_m + REAPPROACH_M), end, anchor, tol)
    if window.same_as(previous):  # never the same window again: widen the far side at least
        window = SearchWindow(window.start_m, window.end_m + widen_step_m(tol), anchor, tol)
    return window


def run_start_m(spans: list[FeatureSpan], tee: FeatureSpan) -> float:
    """Chainage where the straight run leading to ``tee`` begins (the end of the bend or tee before it, or 0)."""
    start = 0.0
    for span in spans:
        if span.start_m >= tee.start_m - 1e-9:
            break
        if span.kind != "straight":
            start = span.end_m
    return start



class ApproachSearch:
    """The windows of one T-branch step at a mapped tee, attempt after attempt (the step's only search state).

    ``chainage_m``: the tee's edge along the pipe; ``floor_chainage_m``: where
    the straight run to it begins (:func:`run_start_m`). Odometry = the
    mission's entry odometry + chainage.
    """

    def __init__(self, chainage_m: float, floor_chainage_m: float, search_m: float) -> None:
        self.chainage_m, self.floor_chainage_m, self.search_m = chainage_m, floor_chainage_m, search_m
        self.window: SearchWindow | None = None
        self.trigger_m: float | None = None
        #: while set, the approach backs up to this odometry before arming (the junction may be behind)
        self.reposition_m: float | None = None

    def first(self, entry_m: float) -> SearchWindow:
        """The first approach's window (the mission's entry odometry ``entry_m``)."""
        return first_window(entry_m + self.chainage_m, self.chainage_m, self.search_m, entry_m + self.floor_chainage_m)

    def begin(self, odometry_m: float, entry_m: float, retry: bool) -> float:
        """Enter an approach at ``odometry_m``: the odometry where it gives up (``missed_junction``).

        ``retry``: the window is the one :meth:`failed` moved to (or a resumed approach's, restored).
        """
        if not retry or self.window is None:
            self.window = self.first(entry_m)
            if odometry_m > self.window.start_m:
                self.reposition_m = self.window.backoff_to_m
        self.trigger_m = None
        return self.window.end_m

    def state(self) -> dict[str, Any]:
        """What a checkpoint keeps (JSON): a resumed step searches the same window (:meth:`restore`)."""
        w = self.window
        return {"window": None if w is None else [w.start_m, w.end_m, w.anchor_m, w.tolerance_m],
                "trigger_m": self.trigger_m, "reposition_m": self.reposition_m}

    def restore(self, state: Mapping[str, Any]) -> None:
        """Back to a :meth:`state` (ValueError/TypeError on a damaged one)."""
        w = state.get("window")
        self.window = None if w is None else SearchWindow(*(float(v) for v in w))
        self.trigger_m = _number(state.get("trigger_m"))
        self.reposition_m = _number(state.get("reposition_m"))

    def backing_up(self, odometry_m: float) -> bool:
        """Still reversing to the window's start; False (and done) once there."""
        if self.reposition_m is not None and odometry_m <= self.reposition_m:
            self.reposition_m = None
        return self.reposition_m is not None

    def failed(self, odometry_m: float, stalled: bool, extra_driven_m: float, entry_m: float) -> float:
        """An attempt failed at ``odometry_m``: the next window, and the odometry to back off to before it."""
        assert self.window is not None
        self.window = retry_window(
            self.window, self.search_m, trigger_m=self.trigger_m,
            stalled_m=odometry_m if stalled and self.trigger_m is None else None,
            extra_driven_m=extra_driven_m, floor_m=entry_m + self.floor_chainage_m)
        self.reposition_m = None
        return self.window.backoff_to_m


def _number(value: Any) -> float | None:
    return None if value is None else float(value)
