"""Does the step sequence fit the pipe network? Errors name the pipe feature.

Conventions (docs/mission-files.md; the simulator and the engine use the same):

* the robot's head starts at distance 0, at the start of segment 0;
* odometry is distance along the pipe's centre line;
* a tee's path length through the junction is the pipe's inner diameter, a
  bend's is ``radius_m · angle`` (radians);
* ``straight`` stays inside straight pipe (consecutive straight segments join;
  it may overrun by :data:`TOLERANCE_M`), never into a bend or tee;
* ``bend`` takes the next feature, which must be a bend no more than
  :data:`TOLERANCE_M` ahead, of the same angle (within
  :data:`ANGLE_TOLERANCE_DEG`) and plane (within the step's
  ``roll_tolerance_deg``); afterwards the head is at the bend's end;
* ``tbranch`` takes the next feature, which must be a tee no further than
  ``search_m`` ahead, left by the step's ``exit``; afterwards the head is
  ``settle_m`` into the exit leg;
* ``inspect`` does not move; ``return`` goes back to 0 (``to: entry``) or by
  ``distance_m``, which must not exceed the distance from the entry;
* a plugin step's motion is unknown, so checking stops there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel

from airo_mission.errors import ErrorItem
from airo_mission.mission.chainage import odometry_tolerance_m
from airo_mission.mission.model import (
    BendParams,
    InspectParams,
    PluginStep,
    ReturnParams,
    StraightParams,
    TBranchParams,
    step_kind,
    step_params,
)
from airo_mission.mission.pipe import PipeBend, PipeNetwork, PipeStraight, PipeTee
from airo_mission.mission.positions import PathT, PositionMap, dotted

__all__ = [
    "TOLERANCE_M",
    "ANGLE_TOLERANCE_DEG",
    "Feature",
    "pipe_features",
    "describe_feature",
    "check_feasibility",
    "feasibility_report",
]

TOLERANCE_M = 0.1
ANGLE_TOLERANCE_DEG = 1.0
_EPS = 1e-9


@dataclass(frozen=True)
class Feature:
    """One segment laid out along the centre line: [start_m, end_m)."""

    index: int
    kind: str  # straight | bend | tee
    params: Any
    start_m: float
    end_m: float

    @property
    def length_m(self) -> float:
        return self.end_m - self.start_m


def pipe_features(pipe: PipeNetwork) -> list[Feature]:
    """Segments with their start and end distance from the entry (path-length conventions)."""
    out: list[Feature] = []
    s = 0.0
    for i, params in pipe.features:
        if isinstance(params, PipeStraight):
            kind, length = "straight", params.length_m
        elif isinstance(params, PipeBend):
            kind, length = "bend", params.radius_m * math.radians(params.angle_deg)
        else:
            kind, length = "tee", pipe.inner_diameter_m
        out.append(Feature(i, kind, params, s, s + length))
        s += length
    return out


def describe_feature(f: Feature) -> str:
    """``segment 2 (tee, entry main → exit branch)``: how errors name a pipe feature."""
    p = f.params
    if isinstance(p, PipeTee):
        what = f"tee, entry {p.entry} → exit {p.exit}"
    elif isinstance(p, PipeBend):
        what = f"bend, {p.angle_deg:g}° in plane {p.plane_deg:g}°"
    else:
        what = f"straight, {f.length_m:.2f} m"
    return f"segment {f.index} ({what})"


def _angle_diff(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


class _Walk:
    def __init__(self, pipe: PipeNetwork, file: str, positions: PositionMap) -> None:
        self.features = pipe_features(pipe)
        self.diameter_m = pipe.inner_diameter_m
        self.total_m = self.features[-1].end_m if self.features else 0.0
        self.s = 0.0
        self.file, self.positions = file, positions
        self.items: list[ErrorItem] = []
        self.warnings: list[ErrorItem] = []

    def warn(self, path: PathT, message: str) -> None:
        line, col = self.positions.of_value(path)
        self.warnings.append(ErrorItem(self.file, line, col, dotted(path), message))

    def error(self, path: PathT, message: str, *, key: bool = True) -> None:
        line, col = self.positions.of_key(path) if key else self.positions.of_value(path)
        self.items.append(ErrorItem(self.file, line, col, dotted(path), message))

    def at(self, s: float) -> Feature | None:
        """The feature the head is in at ``s`` (at a boundary: the one that starts there)."""
        for f in self.features:
            if f.start_m - _EPS <= s < f.end_m - _EPS:
                return f
        return None

    def next_feature(self, s: float) -> Feature | None:
        """The first bend or tee at or after ``s``."""
        for f in self.features:
            if f.kind != "straight" and f.end_m - _EPS > s:
                return f
        return None

    def straight_end(self, f: Feature) -> float:
        """End of the straight run (consecutive straight segments) that contains ``f``."""
        end = f.end_m
        for g in self.features[f.index + 1:]:
            if g.kind != "straight":
                break
            end = g.end_m
        return end


def _where(s: float) -> str:
    return f"{s:.2f} m from the entry"


def _straight(w: _Walk, p: StraightParams, path: PathT) -> bool:
    f = w.at(w.s)
    if f is None:
        w.error(path, f"the pipe ends at {w.total_m:.2f} m: no pipe left for a straight of "
                f"{p.distance_m:g} m from {_where(w.s)}")
        return False
    if f.kind != "straight":
        w.error(path, f"the head is inside {describe_feature(f)} at {_where(w.s)}; "
                f"a straight step needs straight pipe (use a {'tbranch' if f.kind == 'tee' else 'bend'}"
                " step here)")
        return False
    end = w.straight_end(f)
    target = w.s + p.distance_m
    if target > end + TOLERANCE_M:
        nxt = w.at(end)
        ahead = describe_feature(nxt) if nxt is not None else "the end of the pipe"
        w.error((*path, "distance_m"), f"a straight of {p.distance_m:g} m starting {_where(w.s)}"
                f" runs {target - end:.2f} m past the end of straight pipe at {end:.2f} m, where "
                f"{ahead} begins; at most {max(end - w.s, 0.0):.2f} m fit")
        return False
    w.s = min(target, end)
    return True


def _bend(w: _Walk, p: BendParams, path: PathT) -> bool:
    f = w.next_feature(w.s)
    if f is None or f.kind != "bend":
        ahead = describe_feature(f) if f is not None else "no bend (the pipe ends)"
        w.error(path, f"a bend step needs a bend ahead, but the next feature (the head is "
                f"{_where(w.s)}) is {ahead}")
        return False
    pb: PipeBend = f.params
    gap = f.start_m - w.s
    if gap > TOLERANCE_M + _EPS:
        w.error(path, f"{describe_feature(f)} starts {gap:.2f} m ahead (the head is "
                f"{_where(w.s)}); a bend step drives only through the bend itself: drive to it "
                "with a straight step first")
    if _angle_diff(p.angle_deg, pb.angle_deg) > ANGLE_TOLERANCE_DEG:
        w.error((*path, "angle_deg"), f"angle {p.angle_deg:g}° does not match the "
                f"{pb.angle_deg:g}° of {describe_feature(f)}; tolerance {ANGLE_TOLERANCE_DEG:g}°")
    if _angle_diff(p.plane_deg, pb.plane_deg) > p.roll_tolerance_deg:
        w.error((*path, "plane_deg"), f"bend plane {p.plane_deg:g}° does not match the plane "
                f"{pb.plane_deg:g}° of {describe_feature(f)} within roll_tolerance_deg "
                f"{p.roll_tolerance_deg:g}°")
    w.s = f.end_m
    return True


def _tbranch(w: _Walk, p: TBranchParams, path: PathT) -> bool:
    f = w.next_feature(w.s)
    if f is None or f.kind != "tee":
        ahead = describe_feature(f) if f is not None else "no tee (the pipe ends)"
        w.error(path, f"a tbranch step needs a tee ahead, but the next feature (the head is "
                f"{_where(w.s)}) is {ahead}")
        return False
    tee: PipeTee = f.params
    gap = max(f.start_m - w.s, 0.0)
    if gap > p.search_m + _EPS:
        w.error(path, f"{describe_feature(f)} is {gap:.2f} m ahead (the head is {_where(w.s)}),"
                f" beyond search_m {p.search_m:g} m: drive closer with a straight step first "
                "(the paper starts 0.2-0.3 m before the junction)")
    _search_window(w, p, path, f)
    if p.exit != tee.exit:
        w.error((*path, "exit"), f"exit '{p.exit}' does not match {describe_feature(f)}, which "
                f"leaves by the {tee.exit}", key=False)
    if tee.turns:  # issue 28 item 5: the pure check is robot/turn_path.py (h6), the default robot's geometry
        from airo_mission.robot.params import RobotParams
        from airo_mission.robot.turn_path import trajectory_problem

        problem = trajectory_problem(p.trajectory.alpha_deg, p.trajectory.beta_deg, RobotParams(), w.diameter_m)
        if problem is not None:
            w.error((*path, "trajectory"), problem)
    after = w.features[f.index + 1] if f.index + 1 < len(w.features) else None
    if after is None or after.kind != "straight":
        w.error(path, f"{describe_feature(f)} has no straight exit leg after it"
                + (f" ({describe_feature(after)} follows)" if after is not None else ""))
        return False
    if p.settle_m > w.straight_end(after) - after.start_m + TOLERANCE_M:
        w.error((*path, "settle_m"), f"settle_m {p.settle_m:g} m is longer than the exit leg "
                f"({w.straight_end(after) - after.start_m:.2f} m)")
        return False
    w.s = after.start_m + p.settle_m
    return True


def _search_window(w: _Walk, p: TBranchParams, path: PathT, tee: Feature) -> None:
    """A written ``search_m`` smaller than the odometry tolerance at the tee: the window may end before it.

    ``search_m`` is counted from the map's tee by odometry, which is up to
    2 cm + 2 % of the chainage out (mission/chainage.py): 0.81 m at 39.5 m,
    so a 0.5 m window ends before the real junction as often as not. The
    value to write is the tolerance rounded up to the next 5 cm. A warning:
    the engine widens its window itself; this is for the person.
    """
    if "search_m" not in p.model_fields_set:
        return
    tolerance = odometry_tolerance_m(tee.start_m)
    if p.search_m + _EPS >= tolerance:
        return
    advice = math.ceil(tolerance * 20 - 1e-9) / 20
    w.warn((*path, "search_m"), f"search_m {p.search_m:g} m is smaller than the odometry tolerance at "
           f"{describe_feature(tee)} ({tolerance:.2f} m at {tee.start_m:.2f} m of chainage: 2 cm + 2 %): "
           f"the window can end before the junction; write search_m: {advice:g}")


def _return(w: _Walk, p: ReturnParams, path: PathT) -> bool:
    if p.to == "entry":
        w.s = 0.0
        return True
    assert p.distance_m is not None
    if p.distance_m > w.s + TOLERANCE_M:
        w.error((*path, "distance_m"), f"return of {p.distance_m:g} m is more than the "
                f"{w.s:.2f} m travelled from the entry")
        return False
    w.s = max(w.s - p.distance_m, 0.0)
    return True


def check_feasibility(
    steps: list[BaseModel | None],
    pipe: PipeNetwork,
    file: str,
    positions: PositionMap,
) -> list[ErrorItem]:
    """Errors where the steps do not fit ``pipe``; stops at the first step it cannot follow."""
    return feasibility_report(steps, pipe, file, positions)[0]


def feasibility_report(
    steps: list[BaseModel | None],
    pipe: PipeNetwork,
    file: str,
    positions: PositionMap,
) -> tuple[list[ErrorItem], list[ErrorItem]]:
    """(errors, warnings) of the steps against ``pipe``, walking until a step cannot be followed."""
    w = _Walk(pipe, file, positions)
    for i, step in enumerate(steps):
        if step is None or isinstance(step, PluginStep):
            break  # invalid (already reported) or a plugin: position unknown from here on
        kind = step_kind(step)
        params = step_params(step)
        path: PathT = ("steps", i, kind)
        if isinstance(params, StraightParams):
            ok = _straight(w, params, path)
        elif isinstance(params, BendParams):
            ok = _bend(w, params, path)
        elif isinstance(params, TBranchParams):
            ok = _tbranch(w, params, path)
        elif isinstance(params, ReturnParams):
            ok = _return(w, params, path)
        else:
            assert isinstance(params, InspectParams)
            ok = True
        if not ok:
            break
    return w.items, w.warnings
