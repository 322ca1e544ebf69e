"""The pipe as built: true straight lengths from the map and a declared as-built error (issue 28 item 4).

A pipe file is a map: chainages from drawings or a survey, good to a few
centimetres at best, and a robot's datum (where it was put in) is another
few. The engine plans with the map — the map-aware strategy arms its
detector around the *mapped* edge — while the simulator must lay the pipe
as it really is, or a campaign can never show what a wrong map costs. Only
straights stretch: a bend's arc and a tee's opening are fittings of known
size; their positions move with the straights between them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from airo_mission.errors import BackendError
from airo_mission.mission.pipe import PipeNetwork, PipeStraight

if TYPE_CHECKING:  # the options module imports the mission package, which imports it back
    from airo_mission.backends.sim.options import AsBuiltError

__all__ = ["true_straight_lengths", "is_exact", "as_built_problem"]


def is_exact(error: AsBuiltError | None) -> bool:
    """The pipe is its map (the default option)."""
    return error is None or (error.offset_m == 0.0 and error.scale == 1.0 and not error.features)


def _neighbour_straight(pipe: PipeNetwork, segment: int, step: int) -> int | None:
    """Index of the straight right before (``step`` −1) or after (+1) ``segment``, None if it is not a straight."""
    j = segment + step
    if 0 <= j < len(pipe.segments) and isinstance(pipe.features[j][1], PipeStraight):
        return j
    return None


def true_straight_lengths(pipe: PipeNetwork, error: AsBuiltError | None) -> dict[int, float]:
    """Segment index → true length [m] of every straight of ``pipe`` under ``error``.

    ``offset_m`` lengthens the first segment when it is a straight (a datum
    error moves everything); a feature's own offset lengthens the straight
    before it and shortens the one after it. A feature without a straight
    before it, an index that is not a bend or tee, or a straight made shorter
    than nothing is a :class:`BackendError` naming the segment.
    """
    features = pipe.features
    lengths = {i: seg.length_m for i, seg in features if isinstance(seg, PipeStraight)}
    if is_exact(error):
        return lengths
    assert error is not None
    lengths = {i: length * error.scale for i, length in lengths.items()}
    if error.offset_m:
        if 0 not in lengths:
            raise BackendError("as_built.offset_m needs the pipe to start with a straight (segment 0)")
        lengths[0] += error.offset_m
    for item in error.features:
        if item.segment >= len(features) or isinstance(features[item.segment][1], PipeStraight):
            raise BackendError(f"as_built.features: segment {item.segment} is not a bend or tee of the pipe file")
        before = _neighbour_straight(pipe, item.segment, -1)
        if before is None:
            raise BackendError(f"as_built.features: segment {item.segment} has no straight before it to move it")
        lengths[before] += item.offset_m
        after = _neighbour_straight(pipe, item.segment, +1)
        if after is not None:
            lengths[after] -= item.offset_m
    for i, length in lengths.items():
        if length < 0.0:
            raise BackendError(f"as-built error makes straight segment {i} {length:.3f} m long (less than nothing)")
    return lengths


def as_built_problem(pipe: PipeNetwork, error: AsBuiltError | None) -> str | None:
    """Why ``error`` cannot be laid on ``pipe`` (what ``validate`` reports), or None."""
    try:
        true_straight_lengths(pipe, error)
    except BackendError as exc:
        return str(exc)
    return None
