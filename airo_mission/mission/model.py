"""The mission file model (v1): what an inspector writes, as pydantic models.

Every model forbids unknown keys. Steps and backends are one-key mappings
(the key names the kind); built-in kinds are validated here, plugin kinds are
checked against the registries by the loader. Field names carry units.
Cross-field checks that depend on the robot (speeds, torques, joint range)
run against the robot profile the mission names, with its overrides.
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

from airo_mission.mission import timing
from airo_mission.mission.backend_options import (
    BackendSpec,
    CanOptions,
    FaultInjection,
    NoiseOptions,
    ReplayOptions,
    SimOptions,
)
from airo_mission.mission.job import JobInfo
from airo_mission.mission.pipe import StrictModel, check_version, single_key

__all__ = [
    "Mission", "OperatorPolicy", "JobInfo", "NoiseOptions", "FaultInjection", "SimOptions", "CanOptions",
    "ReplayOptions", "BackendSpec", "ControlDefaults", "Safety", "Trajectory", "RetryPolicy", "THRESHOLD_FIELDS",
    "StraightParams", "BendParams", "TBranchParams", "InspectParams", "ReturnParams", "Step", "BUILTIN_STEP_KINDS",
    "DEFAULT_DETECTOR",
]

# Backend options live in backend_options.py (re-exported here).


# ---------------------------------------------------------------- defaults


class ControlDefaults(StrictModel):
    torque_nm: float = Field(-1.0, description="τ3d under torque control")
    speed_mps: float = Field(0.05, gt=0, description="wheel speed, at most the robot's maximum")
    torque_filter_cutoff_hz: float = Field(1.36, gt=0, le=25, description="RC filter on τ3")


class Safety(StrictModel):
    max_joint_torque_nm: float = Field(3.76, gt=0, description="Table I: continuous")
    peak_joint_torque_nm: float = Field(15.0, gt=0, description="Table I: peak")
    sensor_timeout_s: float = Field(0.2, gt=0, le=10)
    mission_timeout_s: float = Field(1800.0, gt=0, le=86_400)
    max_tracking_error_deg: float = Field(15.0, gt=0, le=90, description="θ3 vs θ3d in angle mode")
    stuck_sensor_s: float | None = Field(
        0.5, gt=0, le=60,
        description="fault when a potentiometer repeats its exact reading in fresh frames for this long "
        "(analog pots are never that still; only on backends whose sensors are noisy); null = off",
    )

    @model_validator(mode="after")
    def _order(self) -> Safety:
        if self.max_joint_torque_nm > self.peak_joint_torque_nm:
            raise ValueError("max_joint_torque_nm cannot exceed peak_joint_torque_nm")
        return self


# ---------------------------------------------------------------- steps


class StraightParams(StrictModel):
    distance_m: float = Field(gt=0, le=1000)
    speed_mps: float | None = Field(None, gt=0)
    torque_nm: float | None = None


class BendParams(StrictModel):
    angle_deg: float = Field(gt=0, le=180)
    plane_deg: float = Field(0.0, ge=-180, le=180, description="bend plane the robot rolls to")
    roll_tolerance_deg: float = Field(10.0, gt=0, le=90)
    speed_mps: float | None = Field(None, gt=0)
    torque_nm: float | None = None


class Trajectory(StrictModel):
    """Cosine trajectory of the middle joint, eq. (17): θ3 = −α·cos(ωt) + β."""

    alpha_deg: float = Field(35.0, gt=0, le=90)
    beta_deg: float = Field(15.0, ge=-90, le=90)
    omega_rad_s: float = Field(1.6, gt=0, le=10)
    periods: float = Field(1.0, gt=0, le=4, description="how much of the cosine to follow")


THRESHOLD_FIELDS = ("threshold_deg", "threshold_sigma")
"""Detector parameters ``retry.adapt`` may change per attempt (and ``--sweep`` may set)."""


class Adaptations(StrictModel):
    """Per-attempt changes: element k applies to attempt k+1 (the last one repeats)."""

    threshold_deg: list[float] | None = Field(None, min_length=1, max_length=100)
    #: the same for detectors whose threshold is in σ units (cusum, sea_torque)
    threshold_sigma: list[float] | None = Field(None, min_length=1, max_length=100)
    omega_rad_s: list[float] | None = Field(None, min_length=1, max_length=100)
    backoff_m: list[float] | None = Field(None, min_length=1, max_length=100)


class RetryPolicy(StrictModel):
    attempts: int = Field(3, ge=1, le=100, description="attempts in all, the first included")
    backoff_m: float = Field(
        0.25, gt=0, le=10,
        description="reverse this far after a failed attempt; in a tbranch step the default is its search_m",
    )
    adapt: Adaptations | None = None


DEFAULT_DETECTOR: dict[str, dict[str, Any]] = {
    "moving_average": {"threshold_deg": 1.0, "min_samples": 10}
}


class TBranchParams(StrictModel):
    exit: Literal["main", "branch"]
    trajectory: Trajectory = Trajectory()
    detector: dict[str, dict[str, Any]] = Field(
        default_factory=lambda: {k: dict(v) for k, v in DEFAULT_DETECTOR.items()},
        description="one detector name with its parameters",
    )
    search_m: float = Field(0.5, gt=0, le=100, description="beyond this with no trigger: missed")
    timeout_s: float = Field(
        10.0, gt=0, le=3600,
        description="per attempt, from the trigger; in a mission the default is the paper's 10 s or, when "
        "longer, 1.5 x (traverse time + settle_m / speed) rounded up (docs/mission-files.md)",
    )
    settle_m: float = Field(0.1, ge=0, le=10, description="odometry that proves the traverse")
    retry: RetryPolicy = RetryPolicy()
    speed_mps: float | None = Field(None, gt=0)
    torque_nm: float | None = None
    # map-aware strategy (docs/detection.md, "Map-aware T-branch"); None keeps the detector armed all approach
    arm_window_m: float | None = Field(None, gt=0, le=10, description="arm the detector only within ± this of "
                                       "the junction the pipe map expects (widened by the odometry tolerance)")
    approach_speed_mps: float | None = Field(None, ge=0.01, description="wheel speed inside the arming window, "
                                             "at least twice the stall check's 5 mm/s")
    false_trigger_budget: float | None = Field(None, gt=0, lt=1, description="probability of a false trigger "
                                               "per approach the detector's threshold is set for (needs arm_window_m)")

    @model_validator(mode="after")
    def _backoff_default(self) -> TBranchParams:
        """Without ``retry.backoff_m`` a retry backs off ``search_m``: back to where the search began.

        A shorter back-off makes every retry after a missed junction start
        further on (validate warns about it), so the default never does.
        """
        if "backoff_m" not in self.retry.model_fields_set:
            self.__dict__["retry"] = self.retry.model_copy(update={"backoff_m": min(self.search_m, 10.0)})
        return self

    @model_validator(mode="before")
    @classmethod
    def _detector_shape(cls, data: Any) -> Any:
        if isinstance(data, dict) and "detector" in data:
            det = data["detector"]
            if isinstance(det, dict) and len(det) == 1:
                (name, params), = det.items()
                if params is None:
                    data = {**data, "detector": {name: {}}}
            elif det is not None:
                raise ValueError("detector names exactly one detector with its parameters")
        return data


class InspectParams(StrictModel):
    label: str = Field(min_length=1, max_length=200)
    dwell_s: float = Field(5.0, ge=0, le=3600)
    capture: dict[str, dict[str, Any]] | None = Field(
        None, description="one capture plugin with its parameters, e.g. {snapshot: {}} (docs/report.md)"
    )
    code: str | None = Field(None, min_length=1, max_length=50, description="observation code (EN 13508-2, PACP)")
    note: str | None = Field(None, max_length=2000, description="free text for the report")

    @model_validator(mode="after")
    def _one_capture(self) -> InspectParams:
        if self.capture is not None and len(self.capture) != 1:
            raise ValueError("capture names exactly one capture plugin with its parameters")
        return self


class ReturnParams(StrictModel):
    """Drive back: to the entry (``to: entry``) or by ``distance_m``."""

    to: Literal["entry"] | None = None
    distance_m: float | None = Field(None, gt=0, le=1000)
    speed_mps: float | None = Field(None, gt=0)

    @model_validator(mode="after")
    def _one_target(self) -> ReturnParams:
        if (self.to is None) == (self.distance_m is None):
            raise ValueError("return needs exactly one of 'to: entry' or 'distance_m'")
        return self


class StraightStep(StrictModel):
    straight: StraightParams


class BendStep(StrictModel):
    bend: BendParams


class TBranchStep(StrictModel):
    tbranch: TBranchParams


class InspectStep(StrictModel):
    inspect: InspectParams


class ReturnStep(StrictModel):
    return_: ReturnParams = Field(alias="return")
    model_config = ConfigDict(
        extra="forbid", frozen=True, strict=True, populate_by_name=True, allow_inf_nan=False
    )


class PluginStep(BaseModel):
    """A step kind provided by a plugin; its parameters are checked by the plugin's model."""

    model_config = ConfigDict(extra="allow", frozen=True)


BUILTIN_STEP_KINDS = ("straight", "bend", "tbranch", "inspect", "return")


def _step_kind(value: Any) -> str | None:
    key = single_key(value)
    if key == "return_":
        return "return"
    if key is None:
        return None
    return key if key in BUILTIN_STEP_KINDS else "plugin"


Step = Annotated[
    Annotated[StraightStep, Tag("straight")]
    | Annotated[BendStep, Tag("bend")]
    | Annotated[TBranchStep, Tag("tbranch")]
    | Annotated[InspectStep, Tag("inspect")]
    | Annotated[ReturnStep, Tag("return")]
    | Annotated[PluginStep, Tag("plugin")],
    Discriminator(
        _step_kind,
        custom_error_type="step_kind",
        custom_error_message=(
            "a step is one mapping with one key naming its kind: "
            "straight, bend, tbranch, inspect, return or a plugin step"
        ),
    ),
]


def step_kind(step: BaseModel) -> str:
    """The kind name of a validated step (``straight``, ..., or the plugin's name)."""
    if isinstance(step, PluginStep):
        return next(iter(step.model_extra or {}))
    return _step_kind(step) or "?"


def step_params(step: BaseModel) -> Any:
    """The parameters of a validated step: its model, or a plugin's raw mapping."""
    if isinstance(step, PluginStep):
        return next(iter((step.model_extra or {}).values()))
    return next(iter(step.__dict__.values()))


# ---------------------------------------------------------------- operator


class OperatorPolicy(StrictModel):
    """What the operator must confirm and may skip (FlexBE's autonomy levels; docs/operating.md).

    ``confirm`` lists transitions the engine waits for the operator's
    ``resume`` before: ``retry`` (each back-off after a failed T-branch
    attempt) and ``return`` (a ``return`` step, and ``on_abort: return``'s
    drive back). The T-branch switch is never held: detection must act
    within a tick. ``allow_skip`` lists the step kinds ``skip`` may end.
    ``max_hold_s`` bounds a hold: a run nobody resumes (a dry-run with a
    confirmation and no operator script) aborts instead of waiting forever.
    """

    confirm: list[Literal["retry", "return"]] = Field(
        default_factory=list, description="transitions that wait for the operator's resume"
    )
    allow_skip: list[str] = Field(
        default_factory=lambda: ["inspect"], description="step kinds the operator may skip"
    )
    max_hold_s: float = Field(
        1800.0, gt=0, le=86_400, description="a hold (or a confirmation nobody gives) longer than this aborts"
    )

    @field_validator("confirm", mode="before")
    @classmethod
    def _never_the_switch(cls, value: Any) -> Any:
        if isinstance(value, list) and "switch" in value:
            raise ValueError(
                "the T-branch switch is never held for confirmation (detection must act within a tick); "
                "confirm takes retry and return"
            )
        return value


# ---------------------------------------------------------------- mission


class Mission(StrictModel):
    """A whole mission file, version 1."""

    version: Literal[1]
    name: str = Field(min_length=1, max_length=200)
    description: str = Field("", max_length=10_000)
    robot: str = Field("airo-5.2", min_length=1)
    robot_overrides: dict[str, float] = Field(default_factory=dict)
    plugins: list[str] = Field(default_factory=list, description="plugin packages it needs")
    pipe: str | None = Field(None, min_length=1, max_length=4096)
    backend: BackendSpec = Field(
        default_factory=lambda: BackendSpec.model_validate({"sim": {}}),
        description="one backend by its registry name with its options, e.g. sim: {seed: 1}",
    )
    control: ControlDefaults = ControlDefaults()
    safety: Safety = Safety()
    on_abort: Literal["stop", "return"] = Field("stop", description="'return' drives to the entry")
    operator: OperatorPolicy = Field(default_factory=OperatorPolicy)
    job: JobInfo | None = Field(None, description="job data for the inspection report (site, pipe, client, ...)")
    steps: list[Step] = Field(min_length=1, max_length=10_000)

    @field_validator("version", mode="before")
    @classmethod
    def _version(cls, value: Any) -> Any:
        return check_version(value, "mission file")

    @field_validator("steps", mode="before")
    @classmethod
    def _some_steps(cls, value: Any) -> Any:
        if isinstance(value, list) and not value:
            raise ValueError("a mission needs at least one step, e.g. steps: [{straight: {distance_m: 0.5}}]")
        return value

    @model_validator(mode="after")
    def _tbranch_timeouts(self) -> Mission:
        """Each T-branch step without ``timeout_s`` gets one from its speed (mission/timing.py).

        A fixed 10 s aborts every slow run (0.0125 m/s needs ~12 s to settle);
        the engine reads ``params.timeout_s`` as a plain float, so it is filled
        in here, where the mission's speed is known.
        """
        steps: list[Any] = []
        for step in self.steps:
            if isinstance(step, TBranchStep) and "timeout_s" not in step.tbranch.model_fields_set:
                p = step.tbranch
                adapt = p.retry.adapt
                travel_s = timing.traverse_s(p.trajectory.omega_rad_s, p.trajectory.periods,
                                      adapt.omega_rad_s if adapt is not None else None)
                timeout = timing.default_timeout_s(travel_s, p.settle_m, p.speed_mps or self.control.speed_mps)
                step = step.model_copy(update={"tbranch": p.model_copy(update={"timeout_s": timeout})})
            steps.append(step)
        self.__dict__["steps"] = steps  # frozen model: set once, during validation
        return self

    def planned_s(self) -> float:
        """Seconds the route takes as planned (mission/timing.py, ``route_planned_s``)."""
        return timing.route_planned_s([(step_kind(s), step_params(s)) for s in self.steps], self.control.speed_mps)

    @model_validator(mode="after")
    def _mission_timeout(self) -> Mission:
        """No ``safety.mission_timeout_s``: 1.5 x the planned time, at least 1800 s (mission/timing.py)."""
        if "mission_timeout_s" not in self.safety.model_fields_set:
            timeout = timing.default_mission_timeout_s(self.planned_s())
            self.__dict__["safety"] = self.safety.model_copy(update={"mission_timeout_s": timeout})
        return self
    # Robot-dependent checks (speeds, torques, joint range against the profile
    # with its overrides) run in the loader, where each error gets its position.
