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
    model_validator,
)

from airo_mission.mission.pipe import single_key

__all__ = [
    "Mission",
    "JobInfo",
    "NoiseOptions",
    "FaultInjection",
    "SimOptions",
    "CanOptions",
    "ReplayOptions",
    "BackendSpec",
    "ControlDefaults",
    "Safety",
    "Trajectory",
    "RetryPolicy",
    "THRESHOLD_FIELDS",
    "StraightParams",
    "BendParams",
    "TBranchParams",
    "InspectParams",
    "ReturnParams",
    "Step",
    "BUILTIN_STEP_KINDS",
    "DEFAULT_DETECTOR",
]


class _Strict(BaseModel):
    # allow_inf_nan=False: .nan or .inf in a mission is always a mistake.
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


# ---------------------------------------------------------------- backends


class NoiseOptions(_Strict):
    """Sensor noise of the simulator (PHYSICS.md, "Sensing and noise")."""

    psi2_sigma_deg: float = Field(0.25, ge=0, le=10, description="white noise on ψ2")
    psi1_sigma_deg: float = Field(0.25, ge=0, le=10, description="white noise on ψ1")
    ar1_coefficient: float = Field(0.0, ge=0, lt=1, description="correlation per sample")
    spike_rate_hz: float = Field(0.0, ge=0, le=20, description="rate of impulsive spikes")
    spike_amplitude_deg: float = Field(0.0, ge=0, le=90)
    drift_deg_per_s: float = Field(0.0, ge=-10, le=10, description="slow potentiometer drift")
    adc_step_deg: float = Field(0.0, ge=0, le=5, description="quantisation step, 0 = off")
    odometry_sigma_m_per_m: float = Field(0.002, ge=0, le=0.5)
    wheel_slip_sigma: float = Field(
        0.01, ge=0, le=0.1,
        description="relative scatter of the true distance vs the wheel encoders per drive (x2 reversing), 0 = off",
    )
    wall_friction_sigma_ln: float = Field(
        0.3, ge=0, le=1.0,
        description="lognormal spread (sigma of ln mu) of the wheel-wall friction per tee traverse (surface), 0 = off",
    )


class FaultInjection(_Strict):
    """A fault the simulator injects into its sensor frames (tests, fault drills)."""

    kind: Literal["freeze", "out_of_range", "nan", "torque_spike", "comm_loss"]
    at_s: float = Field(ge=0, description="simulated time the fault starts")
    duration_s: float = Field(1e9, gt=0, description="how long it lasts")


class SimOptions(_Strict):
    seed: int = Field(0, ge=0, lt=2**63)
    noise: NoiseOptions = NoiseOptions()
    faults: list[FaultInjection] = Field(default_factory=list, max_length=100)


class CanOptions(_Strict):
    """Bus settings; absent ones come from python-can's own configuration."""

    interface: str | None = Field(None, min_length=1, max_length=64)
    channel: str | None = Field(None, min_length=1, max_length=256)
    bitrate: int | None = Field(None, gt=0, le=8_000_000)


class ReplayOptions(_Strict):
    log_path: str = Field(min_length=1, max_length=4096)


class BackendSpec(BaseModel):
    """Exactly one of ``sim``, ``can``, ``replay`` or a plugin backend's name."""

    model_config = ConfigDict(extra="allow", frozen=True)

    sim: SimOptions | None = None
    can: CanOptions | None = None
    replay: ReplayOptions | None = None

    @model_validator(mode="before")
    @classmethod
    def _one_key(cls, data: Any) -> Any:
        if not isinstance(data, dict) or len(data) != 1:
            raise ValueError("backend names exactly one backend: sim, can, replay or a plugin")
        (name, options), = data.items()
        if not isinstance(name, str):
            raise ValueError("a backend name is a string")
        if options is None:
            data = {name: {}}
        elif name not in ("sim", "can", "replay") and not isinstance(options, dict):
            raise ValueError(f"options of backend '{name}' must be a mapping")
        return data

    @property
    def name(self) -> str:
        for key in ("sim", "can", "replay"):
            if getattr(self, key) is not None:
                return key
        return next(iter(self.model_extra or {"sim": None}))

    @property
    def options(self) -> Any:
        """The options model (built-ins) or mapping (plugins) of the chosen backend."""
        name = self.name
        if name in ("sim", "can", "replay"):
            return getattr(self, name)
        return (self.model_extra or {})[name]


# ---------------------------------------------------------------- defaults


class ControlDefaults(_Strict):
    torque_nm: float = Field(-1.0, description="τ3d under torque control")
    speed_mps: float = Field(0.05, gt=0, description="wheel speed, at most the robot's maximum")
    torque_filter_cutoff_hz: float = Field(1.36, gt=0, le=25, description="RC filter on τ3")


class Safety(_Strict):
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


class StraightParams(_Strict):
    distance_m: float = Field(gt=0, le=1000)
    speed_mps: float | None = Field(None, gt=0)
    torque_nm: float | None = None


class BendParams(_Strict):
    angle_deg: float = Field(gt=0, le=180)
    plane_deg: float = Field(0.0, ge=-180, le=180, description="bend plane the robot rolls to")
    roll_tolerance_deg: float = Field(10.0, gt=0, le=90)
    speed_mps: float | None = Field(None, gt=0)
    torque_nm: float | None = None


class Trajectory(_Strict):
    """Cosine trajectory of the middle joint, eq. (17): θ3 = −α·cos(ωt) + β."""

    alpha_deg: float = Field(35.0, gt=0, le=90)
    beta_deg: float = Field(15.0, ge=-90, le=90)
    omega_rad_s: float = Field(1.6, gt=0, le=10)
    periods: float = Field(1.0, gt=0, le=4, description="how much of the cosine to follow")


THRESHOLD_FIELDS = ("threshold_deg", "threshold_sigma")
"""Detector parameters ``retry.adapt`` may change per attempt (and ``--sweep`` may set)."""


class Adaptations(_Strict):
    """Per-attempt changes: element k applies to attempt k+1 (the last one repeats)."""

    threshold_deg: list[float] | None = Field(None, min_length=1, max_length=100)
    #: the same for detectors whose threshold is in σ units (cusum, sea_torque)
    threshold_sigma: list[float] | None = Field(None, min_length=1, max_length=100)
    omega_rad_s: list[float] | None = Field(None, min_length=1, max_length=100)
    backoff_m: list[float] | None = Field(None, min_length=1, max_length=100)


class RetryPolicy(_Strict):
    attempts: int = Field(3, ge=1, le=100, description="attempts in all, the first included")
    backoff_m: float = Field(0.25, gt=0, le=10)
    adapt: Adaptations | None = None


DEFAULT_DETECTOR: dict[str, dict[str, Any]] = {
    "moving_average": {"threshold_deg": 1.0, "min_samples": 10}
}


class TBranchParams(_Strict):
    exit: Literal["main", "branch"]
    trajectory: Trajectory = Trajectory()
    detector: dict[str, dict[str, Any]] = Field(
        default_factory=lambda: {k: dict(v) for k, v in DEFAULT_DETECTOR.items()},
        description="one detector name with its parameters",
    )
    search_m: float = Field(0.5, gt=0, le=100, description="beyond this with no trigger: missed")
    timeout_s: float = Field(10.0, gt=0, le=3600, description="per attempt; the paper's goal")
    settle_m: float = Field(0.1, ge=0, le=10, description="odometry that proves the traverse")
    retry: RetryPolicy = RetryPolicy()
    speed_mps: float | None = Field(None, gt=0)
    torque_nm: float | None = None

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


class InspectParams(_Strict):
    label: str = Field(min_length=1, max_length=200)
    dwell_s: float = Field(5.0, ge=0, le=3600)


class ReturnParams(_Strict):
    """Drive back: to the entry (``to: entry``) or by ``distance_m``."""

    to: Literal["entry"] | None = None
    distance_m: float | None = Field(None, gt=0, le=1000)
    speed_mps: float | None = Field(None, gt=0)

    @model_validator(mode="after")
    def _one_target(self) -> ReturnParams:
        if (self.to is None) == (self.distance_m is None):
            raise ValueError("return needs exactly one of 'to: entry' or 'distance_m'")
        return self


class StraightStep(_Strict):
    straight: StraightParams


class BendStep(_Strict):
    bend: BendParams


class TBranchStep(_Strict):
    tbranch: TBranchParams


class InspectStep(_Strict):
    inspect: InspectParams


class ReturnStep(_Strict):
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


# ---------------------------------------------------------------- mission


class JobInfo(_Strict):
    """Who the run is for and where: the header of the inspection report (``airo-mission report``).

    Every field is optional free text; ``--operator NAME`` on run/dry-run
    names the operator when the mission file does not.
    """

    site: str = Field("", max_length=200, description="site or street of the inspection")
    pipe_id: str = Field("", max_length=200, description="the client's identifier of the pipe run")
    client: str = Field("", max_length=200)
    operator: str = Field("", max_length=200, description="who drove the robot")
    notes: str = Field("", max_length=10_000)


class Mission(_Strict):
    """A whole mission file, version 1."""

    version: Literal[1]
    name: str = Field(min_length=1, max_length=200)
    description: str = Field("", max_length=10_000)
    robot: str = Field("airo-5.2", min_length=1)
    robot_overrides: dict[str, float] = Field(default_factory=dict)
    plugins: list[str] = Field(default_factory=list, description="plugin packages it needs")
    pipe: str | None = Field(None, min_length=1, max_length=4096)
    backend: BackendSpec = Field(default_factory=lambda: BackendSpec(sim=SimOptions()))
    control: ControlDefaults = ControlDefaults()
    safety: Safety = Safety()
    on_abort: Literal["stop", "return"] = Field("stop", description="'return' drives to the entry")
    job: JobInfo | None = Field(None, description="job data for the inspection report (site, pipe, client, ...)")
    steps: list[Step] = Field(min_length=1, max_length=10_000)
    # Robot-dependent checks (speeds, torques, joint range against the profile
    # with its overrides) run in the loader, where each error gets its position.
