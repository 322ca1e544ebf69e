"""Chainage: where each pipe segment lies along the centre line, as the simulator lays it out.

Straights by their length, bends by their arc (radius × angle), tees by their
opening (an equal tee: the inner diameter). Chainage 0 is the pipe's entry,
where odometry starts (the mission's entry odometry). One layout for the
engine (a T-branch step knows where its junction is expected), the report,
the observations and calibration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from airo_mission.mission.pipe import PipeBend, PipeNetwork, PipeTee

__all__ = ["FeatureSpan", "lay_out", "tee_spans", "odometry_tolerance_m", "DRIFT_FIXED_M", "DRIFT_FRACTION"]

#: How far odometry may be from the pipe map's chainage: a fixed part (wheel slip, the head's
#: contact point) plus a share of the distance driven (odometry drifts in bends). Measured on the
#: example missions: the inspection route's tee is triggered 1.3 cm before its file chainage of 1.04 m.
DRIFT_FIXED_M = 0.02
DRIFT_FRACTION = 0.02


def odometry_tolerance_m(chainage_m: float) -> float:
    """The odometry tolerance at ``chainage_m`` along the pipe."""
    return DRIFT_FIXED_M + DRIFT_FRACTION * abs(chainage_m)


@dataclass(frozen=True, slots=True)
class FeatureSpan:
    """A pipe segment laid out along the centre line."""

    index: int
    kind: str
    start_m: float
    length_m: float
    params: Any

    @property
    def end_m(self) -> float:
        return self.start_m + self.length_m


def lay_out(pipe: PipeNetwork) -> list[FeatureSpan]:
    """Chainage of each segment, in the pipe file's order."""
    spans, s = [], 0.0
    for i, seg in pipe.features:
        if isinstance(seg, PipeBend):
            kind, length = "bend", math.radians(seg.angle_deg) * seg.radius_m
        elif isinstance(seg, PipeTee):
            kind, length = "tee", pipe.inner_diameter_m
        else:
            kind, length = "straight", seg.length_m
        spans.append(FeatureSpan(i, kind, s, length, seg))
        s += length
    return spans


def tee_spans(pipe: PipeNetwork) -> list[FeatureSpan]:
    """The tees along the pipe (the k-th tbranch step of a mission meets the k-th of these)."""
    return [s for s in lay_out(pipe) if s.kind == "tee"]
