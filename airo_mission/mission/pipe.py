"""Pipe networks: the course a mission runs through.

A pipe file gives the inner diameter and the segments in travel order. Each
straight has an inclination (pitch of the travel direction: +90° going up,
−90° going down); a bend turns by ``angle_deg`` in a plane at ``plane_deg``
around the pipe axis; a tee says which leg the robot enters from and leaves
by, and the inclinations of both, which fixes where gravity acts in the
robot's bending plane at the junction.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    field_validator,
    model_validator,
)

__all__ = [
    "FILE_VERSIONS", "StrictModel", "check_version", "single_key", "StraightSegment", "BendSegment", "TeeSegment",
    "Segment", "PipeNetwork", "ChainageDatum", "feature_label",
]


FILE_VERSIONS = (1,)
"""The mission and pipe file versions this airo-mission reads."""


def check_version(value: Any, what: str) -> Any:
    """``version`` as written, refused unless it is exactly one of :data:`FILE_VERSIONS`.

    No coercion: ``true`` and ``1.0`` compare equal to 1 in Python, so a
    Literal alone would let them through; text and unknown numbers get a
    message that lists the versions that exist (quoting never helps).
    """
    known = ", ".join(str(v) for v in FILE_VERSIONS)
    write = f"write version: {FILE_VERSIONS[-1]}"
    if isinstance(value, bool):
        raise ValueError(f"the version is a whole number (versions that exist: {known}), got "
                         f"{str(value).lower()}; {write}")
    if isinstance(value, float):
        raise ValueError(f"the version is a whole number (versions that exist: {known}), got {value!r}; {write}")
    if isinstance(value, str):
        if value.strip() in {str(v) for v in FILE_VERSIONS}:
            raise ValueError(f"the version is a number, not text: {write} without quotes")
        raise ValueError(f"unknown {what} version '{value}'; the versions that exist: {known} ({write})")
    if isinstance(value, int) and value not in FILE_VERSIONS:
        raise ValueError(f"unknown {what} version {value}; the versions that exist: {known} ({write})")
    return value


class StrictModel(BaseModel):
    """Base of every mission and pipe file model: unknown keys refused, no coercion, frozen."""

    # allow_inf_nan=False: .nan or .inf in a mission is always a mistake.
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)




class _Feature(StrictModel):
    """What a crew calls a segment: an id from the drawings (``T3``) and a name, both optional.

    The report shows them beside the tee or bend (docs/mission-files.md, "Pipe files").
    """

    id: str | None = Field(None, min_length=1, max_length=40, pattern=r"^[^\x00-\x1f\x7f]+$",
                           description="the feature's id on the drawings, e.g. T3 (unique in the file)")
    name: str | None = Field(None, min_length=1, max_length=200, pattern=r"^[^\x00-\x1f\x7f]+$",
                             description="what the crew calls it, e.g. 'service tee, No. 12'")


def feature_label(params: object) -> str:
    """``T3 service tee, No. 12`` (id and name, either or both), or '' when the file names neither."""
    return " ".join(str(v) for v in (getattr(params, "id", None), getattr(params, "name", None)) if v)


class PipeStraight(_Feature):
    length_m: float = Field(gt=0, le=1000, description="length along the axis")
    inclination_deg: float = Field(0.0, ge=-90, le=90, description="+90 = travel straight up")


class PipeBend(_Feature):
    angle_deg: float = Field(gt=0, le=180, description="how far the axis turns")
    radius_m: float = Field(gt=0, le=10, description="centre-line radius of curvature")
    plane_deg: float = Field(0.0, ge=-180, le=180, description="bend plane, around the pipe axis")


class PipeTee(_Feature):
    entry: Literal["main", "branch"] = Field(description="leg the robot comes from")
    exit: Literal["main", "branch"] = Field(description="leg the robot leaves by")
    entry_inclination_deg: float = Field(0.0, ge=-90, le=90)
    exit_inclination_deg: float = Field(0.0, ge=-90, le=90)
    corner: Literal["sharp", "fillet"] = "sharp"

    @model_validator(mode="after")
    def _legs(self) -> PipeTee:
        if self.entry == "branch" and self.exit == "branch":
            raise ValueError("a tee has one branch leg: entry and exit cannot both be 'branch'")
        return self

    @property
    def wall_in_front(self) -> bool:
        """Entering from the branch, the main line's far wall stands ahead of the head."""
        return self.entry == "branch"

    @property
    def turns(self) -> bool:
        """False when the robot goes straight through along the main line."""
        return not (self.entry == "main" and self.exit == "main")


class StraightSegment(StrictModel):
    straight: PipeStraight


class BendSegment(StrictModel):
    bend: PipeBend


class TeeSegment(StrictModel):
    tee: PipeTee


def single_key(value: Any) -> str | None:
    """Discriminator for one-key-per-item lists: the item's only key (None if not one)."""
    if isinstance(value, dict) and len(value) == 1:
        return str(next(iter(value)))
    if isinstance(value, BaseModel):
        return next(iter(type(value).model_fields))
    return None


Segment = Annotated[
    Annotated[StraightSegment, Tag("straight")]
    | Annotated[BendSegment, Tag("bend")]
    | Annotated[TeeSegment, Tag("tee")],
    Discriminator(
        single_key,
        custom_error_type="segment_kind",
        custom_error_message="a segment is one of 'straight', 'bend' or 'tee' with its parameters",
    ),
]


class ChainageDatum(StrictModel):
    """Where chainage 0 (the launch point) is, measured from a reference a crew can find again.

    ``offset_m``: the launch point's chainage from ``reference`` along the pipe
    (positive: the launch point is past the reference in the direction of
    travel). The report adds it to every chainage in a column of its own.
    """

    reference: str = Field(min_length=1, max_length=200, pattern=r"^[^\x00-\x1f\x7f]+$",
                           description="what the datum is, e.g. 'valve V12' or 'manhole MH4'")
    offset_m: float = Field(ge=-100_000, le=100_000, description="the launch point's chainage from the reference")


class PipeNetwork(StrictModel):
    """A pipe run: inner diameter and segments in travel order; what it is made of, and where it starts."""

    version: Literal[1] = 1
    name: str = Field(min_length=1, max_length=200)
    description: str = ""
    inner_diameter_m: float = Field(gt=0, le=2.0)
    material: str | None = Field(None, min_length=1, max_length=100, pattern=r"^[^\x00-\x1f\x7f]+$",
                                 description="e.g. cast iron, PE100, steel")
    nominal_size: str | None = Field(None, min_length=1, max_length=40, pattern=r"^[^\x00-\x1f\x7f]+$",
                                     description="the size as the drawings give it, e.g. '4 in' or 'DN100'")
    chainage_datum: ChainageDatum | None = None
    segments: list[Segment] = Field(min_length=1, max_length=10_000)

    @field_validator("version", mode="before")
    @classmethod
    def _version(cls, value: Any) -> Any:
        return check_version(value, "pipe file")

    @field_validator("segments", mode="before")
    @classmethod
    def _some_segments(cls, value: Any) -> Any:
        if isinstance(value, list) and not value:
            raise ValueError("a pipe file needs at least one segment, e.g. segments: [{straight: {length_m: 1.0}}]")
        return value

    @model_validator(mode="after")
    def _unique_ids(self) -> PipeNetwork:
        seen: dict[str, int] = {}
        for i, params in self.features:
            fid = getattr(params, "id", None)
            if fid is None:
                continue
            if fid in seen:
                raise ValueError(f"segments {seen[fid]} and {i} both have id '{fid}': feature ids are unique")
            seen[fid] = i
        return self

    @property
    def features(self) -> list[tuple[int, PipeStraight | PipeBend | PipeTee]]:
        """(segment index, parameters) in travel order."""
        out: list[tuple[int, PipeStraight | PipeBend | PipeTee]] = []
        for i, seg in enumerate(self.segments):
            out.append((i, next(iter(seg.__dict__.values()))))
        return out
