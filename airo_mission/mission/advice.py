"""Warnings: settings that validate but cannot work as the inspector means them.

``validate`` prints these without failing (exit 0 when there is nothing
else): a unit mix-up that is still in range (``alpha_deg: 0.6``, radians
written into a degrees field), a T-branch back-off shorter than its search
window (after a missed junction every retry starts further on, so retries
creep past the junction), and a ``timeout_s`` shorter than the traverse and
settle need at the step's speed (mission/timing.py). The search window
reaching the next pipe feature needs the pipe map: mission/feasibility.py.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from pydantic import BaseModel

from airo_mission.errors import ErrorItem
from airo_mission.mission.model import BendParams, ControlDefaults, TBranchParams, step_params
from airo_mission.mission.positions import PathT, PositionMap, dotted
from airo_mission.mission.timing import default_timeout_s, needed_s, traverse_s

__all__ = ["mission_warnings"]

_SWING_MAX_RAD = math.pi / 2
"""An eq. (17) swing α of at most π/2 "degrees" (90° in radians) is almost surely radians."""
_BEND_MAX_RAD = math.pi
"""No pipe fitting bends by π (180° in radians) degrees or less."""


class _Warnings:
    def __init__(self, file: str, positions: PositionMap) -> None:
        self.file, self.positions = file, positions
        self.items: list[ErrorItem] = []

    def at(self, path: PathT, message: str) -> None:
        line, col = self.positions.of_value(path)
        self.items.append(ErrorItem(self.file, line, col, dotted(path), message))


def _degrees(rep: _Warnings, path: PathT, value_deg: float, what: str, max_rad: float) -> None:
    if 0 < value_deg <= max_rad + 1e-6:
        rep.at(path, f"{path[-1]} is in degrees: {what} of {value_deg:g}° is hardly any; if you meant "
               f"{value_deg:g} rad, write {math.degrees(value_deg):.4g}")


def _backoff(rep: _Warnings, p: TBranchParams, base: PathT) -> None:
    """Back-off after attempt k (k < attempts) shorter than search_m: retries creep forward.

    Only without a pipe map: with one, the step backs off to before the same
    junction and anchors its search window at it (engine/steps/tbranch.py).
    """
    retry = p.retry
    listed = retry.adapt.backoff_m if retry.adapt is not None else None
    for attempt in range(1, retry.attempts):
        if listed:
            j = min(attempt, len(listed)) - 1
            backoff_m, path = listed[j], (*base, "retry", "adapt", "backoff_m", j)
        else:
            backoff_m, path = retry.backoff_m, (*base, "retry", "backoff_m")
        if backoff_m < p.search_m - 1e-9:
            rep.at(path, f"back-off {backoff_m:g} m is shorter than search_m {p.search_m:g} m: after a "
                   f"missed junction each retry starts {p.search_m - backoff_m:.2f} m further on, so "
                   f"retries creep forward past the junction; make backoff_m at least {p.search_m:g} "
                   f"(or search_m at most {backoff_m:g})")
            return


def _timeout(rep: _Warnings, p: TBranchParams, base: PathT, speed_mps: float) -> None:
    adapt = p.retry.adapt
    travel_s = traverse_s(p.trajectory.omega_rad_s, p.trajectory.periods,
                          adapt.omega_rad_s if adapt is not None else None)
    need_s = needed_s(travel_s, p.settle_m, speed_mps)
    if p.timeout_s >= need_s - 1e-9:
        return
    rep.at((*base, "timeout_s"),
           f"timeout_s {p.timeout_s:g} s cannot be met at {speed_mps:g} m/s: from the trigger the "
           f"traverse takes {travel_s:.2f} s (periods x 2 pi / omega_rad_s) and settle_m "
           f"{p.settle_m:g} m another {p.settle_m / speed_mps:.2f} s, {need_s:.2f} s in all; write at "
           f"least {math.ceil(need_s)} or leave timeout_s out (the default here is "
           f"{default_timeout_s(travel_s, p.settle_m, speed_mps):g} s)")


def mission_warnings(
    steps: Sequence[BaseModel | None],
    control: ControlDefaults | None,
    positions: PositionMap,
    file: str,
    *,
    mapped: bool = False,
) -> list[ErrorItem]:
    """Every warning of a mission's valid steps (invalid ones wait for their errors to be fixed).

    ``mapped``: the mission names a pipe network (its T-branch retries are anchored at the map's junctions).
    """
    rep = _Warnings(file, positions)
    speed_default = (control or ControlDefaults()).speed_mps
    for i, step in enumerate(steps):
        params = step_params(step) if step is not None else None
        if isinstance(params, BendParams):
            _degrees(rep, ("steps", i, "bend", "angle_deg"), params.angle_deg, "a bend", _BEND_MAX_RAD)
        if not isinstance(params, TBranchParams):
            continue
        base: PathT = ("steps", i, "tbranch")
        _degrees(rep, (*base, "trajectory", "alpha_deg"), params.trajectory.alpha_deg, "a swing",
                 _SWING_MAX_RAD)
        if not mapped:
            _backoff(rep, params, base)
        if positions.written((*base, "timeout_s")):  # the file gives it (not the mission's default)
            _timeout(rep, params, base, params.speed_mps or speed_default)
    return rep.items
