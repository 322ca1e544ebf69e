"""Robot parameter sets: AIRo-5.2 from the paper's Tables I and II.

One pydantic model holds every mechanical, sensing and limit parameter the
simulator, the firmware model and the mission checks need. Missions override
parameters by name (``robot_overrides``), the command line with
``--set NAME=VALUE``; unknown names get a "did you mean" error.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from airo_mission.errors import ConfigError
from airo_mission.names import unknown_name
from airo_mission.values import parse_finite, split_assignment

__all__ = [
    "RobotParams", "PROFILES", "TABLE3_ROLL_SIGMA_DEG", "SWEPT_TABLE3_UNLOADING_SHARE", "SWEPT_TABLE3_ROLL_SIGMA_DEG",
    "robot_profile", "apply_overrides", "parse_set_options",
]

INCH_M = 0.0254


class RobotParams(BaseModel):
    """Parameters of one robot; defaults are AIRo-5.2 (Tables I and II of the paper)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = "airo-5.2"

    # Geometry (Table II, Fig. 5)
    pipe_diameter_min_m: float = Field(4 * INCH_M, gt=0, description="Table I: 4 in")
    pipe_diameter_max_m: float = Field(5 * INCH_M, gt=0, description="Table I: 5 in")
    wheel_radius_m: float = Field(0.03, gt=0, description="Rw, omni-wheel")
    sphere_wheel_radius_m: float = Field(0.0325, gt=0, description="Rr, head/tail spherical wheel")
    wheel_pair_width_m: float = Field(0.076, gt=0, description="W, between a pair of omni-wheels")
    link1_length_m: float = Field(0.125, gt=0)
    link2_length_m: float = Field(0.1, gt=0)
    link3_length_m: float = Field(0.1, gt=0)
    link4_length_m: float = Field(0.125, gt=0)
    link1_cog_m: float = Field(0.056, gt=0, description="Lg1")
    link2_cog_m: float = Field(0.06, gt=0, description="Lg2")
    link3_cog_m: float = Field(0.06, gt=0, description="Lg3")
    link4_cog_m: float = Field(0.064, gt=0, description="Lg4")
    link1_mass_kg: float = Field(0.426, gt=0)
    link2_mass_kg: float = Field(0.815, gt=0)
    link3_mass_kg: float = Field(0.815, gt=0)
    link4_mass_kg: float = Field(0.426, gt=0)
    link4_inertia_kg_m2: float = Field(0.002962, gt=0, description="I4 about the head joint")
    head_joint_damping_nms_per_rad: float = Field(0.1, ge=0, description="D6")

    # Head/tail torsion springs (section III-B)
    spring_stiffness_nm_per_deg: float = Field(0.0116, gt=0, description="K")
    spring_natural_angle_deg: float = Field(112.0, description="Θnat4")
    spring_linear_min_deg: float = Field(9.0, description="linear range of the spring, low end")
    spring_linear_max_deg: float = Field(103.0, description="linear range of the spring, high end")
    passive_joint_min_deg: float = Field(9.0, description="working range of the passive joints")
    passive_joint_max_deg: float = Field(85.0)

    # Middle joint SEA and sensing (eqs 1-4)
    sea_stiffness_nm_per_deg: float = Field(0.32, gt=0, description="Ke of AIRo-5.2")
    pot1_gear_ratio: float = Field(1.6, gt=0, description="R1")
    pot2_gear_ratio: float = Field(2.5, gt=0, description="R2")
    middle_joint_min_deg: float = Field(-90.0, description="mechanical range of θ3")
    middle_joint_max_deg: float = Field(90.0)

    # Omni-wheel rubber (Fig. 10): F = a·d^p through (ref deflection, ref force)
    rubber_ref_force_n: float = Field(50.0, gt=0)
    rubber_ref_deflection_m: float = Field(0.002, gt=0)
    rubber_exponent: float = Field(2.1, ge=1.0, description="stiffening exponent p")

    # Limits (Table I)
    max_speed_mps: float = Field(0.08, gt=0)
    joint_speed_rad_s: float = Field(1.43, gt=0)
    max_continuous_torque_nm: float = Field(3.76, gt=0)
    peak_torque_nm: float = Field(15.0, gt=0)
    max_continuous_traction_n: float = Field(202.0, gt=0)
    peak_traction_n: float = Field(808.0, gt=0)
    total_mass_kg: float = Field(2.37, gt=0, description="Table I, without cable")

    # Traction through a tee (docs/simulator.md, "Traction model"); not in the paper
    wheel_wall_friction_coefficient: float = Field(
        0.6, gt=0, le=2.0,
        description="nominal Coulomb friction coefficient mu of the rubber on the pipe wall (dimensionless)",
    )
    sphere_friction_ratio: float = Field(
        1.0, gt=0, le=3.0,
        description="unknown, range [0.67, 1.67]: nominal friction of the silicone spheres sliding on the wall, per the wheels'",
    )
    corner_friction_ratio: float = Field(
        1.0, gt=0, le=3.0,
        description="unknown, range [0.5, 1.33]: nominal friction of the link body on the tee's corner, per the wheels'",
    )
    roll_misalignment_sigma_deg: float = Field(
        0.0, ge=0, le=45,
        description=(
            "fitted (airo-5.2-table3 only; 0 = the derived profile): spread (sigma) of the bending plane's roll"
            " about the tee's plane per attempt on a non-vertical entry leg with no wall in front [deg]"
        ),
    )
    rubber_unloading_share: float = Field(
        1.0, gt=0, le=1.0,
        description=(
            "fitted (airo-5.2-swept-table3 only; 1 = the derived profile): share of the Fig. 10 loading curve's"
            " spring-back the wheel rubber gives back when its load drops (hysteresis)"
        ),
    )
    traverse_corner_resistance_n: float = Field(
        0.0, ge=0,
        description=(
            "fitted (docs/simulator.md, 'Fitted parameters'): drag beyond the derived contact forces when the"
            " front body turns with nothing in front [N]; 0 = the derived forces alone"
        ),
    )

    # Declared unknowns the paper does not state (airo_mission/robot/provenance.py gives each its range)
    turn_window_diameter_fraction: float = Field(
        0.5, gt=0, le=1.0,
        description=(
            "unknown, range [0.4, 0.6]: head travel past the edge, as a share of Dp, by which the turn must start"
            " with nothing in front (rule of thumb: the exit leg's axis, Dp/2 = 52 mm)"
        ),
    )
    release_travel_sphere_fraction: float = Field(
        1.0, gt=0, le=2.0,
        description=(
            "unknown, range [0.8, 1.2]: travel over which the head sphere's support is released, as a share of Rr"
            " (rule of thumb: the rigid sphere rolling over the edge, Rr = 32.5 mm; the silicone's compliance moves it)"
        ),
    )
    swept_turn_model: bool = Field(
        False,
        description=(
            "how the simulator decides a late turn: false (0) the two rules of thumb above; true (1) the swept"
            " turn model: the head sphere rolling over the edge while link 4 turns, then the front pair's swept"
            " path under eq. (17) and the advance against the mouth's far edge (backends/sim/edge_release.py,"
            " robot/turn_path.py)"
        ),
    )
    sphere_edge_indentation_m: float = Field(
        0.001, ge=0, le=0.01,
        description=(
            "unknown, range [0, 0.0025]: how far the hand-cast silicone sphere is pressed in at the edge, which"
            " shortens its radius there ('swept' turn model only) [m]"
        ),
    )
    gravity_preload_fraction: float = Field(
        0.5, ge=0, le=1.0,
        description=(
            "unknown, range [0.25, 0.75]: share of links 1-2's weight across the pipe pressing the p3 wheel"
            " (rule of thumb: half, two supports per wall)"
        ),
    )
    firmware_torque_kp: float = Field(40.0, ge=0, description="unknown, range [20, 80]: Kτp of eq. (16) [1/s]")
    firmware_torque_ki: float = Field(400.0, ge=0, description="unknown, range [200, 800]: Kτi of eq. (16) [1/s²]")
    firmware_angle_kp: float = Field(10.0, ge=0, description="unknown, range [5, 20]: Kp of eq. (14) [1/s]")
    firmware_angle_ki: float = Field(25.0, ge=0, description="unknown, range [12.5, 50]: Ki of eq. (14) [1/s²]")

    @model_validator(mode="after")
    def _check_ranges(self) -> RobotParams:
        if self.pipe_diameter_min_m > self.pipe_diameter_max_m:
            raise ValueError("pipe_diameter_min_m must not exceed pipe_diameter_max_m")
        if self.middle_joint_min_deg >= self.middle_joint_max_deg:
            raise ValueError("middle_joint_min_deg must be below middle_joint_max_deg")
        if self.max_continuous_torque_nm > self.peak_torque_nm:
            raise ValueError("max_continuous_torque_nm must not exceed peak_torque_nm")
        return self

    @property
    def spring_stiffness_nm_per_rad(self) -> float:
        """K in Nm/rad, as used inside the ODE of eq. (9)."""
        return self.spring_stiffness_nm_per_deg * 180.0 / math.pi

    @property
    def links_mass_kg(self) -> float:
        """M of eq. (11): the sum of the four links."""
        return self.link1_mass_kg + self.link2_mass_kg + self.link3_mass_kg + self.link4_mass_kg


TABLE3_ROLL_SIGMA_DEG = 13.1
"""Fitted to Table III (``python -m airo_mission.campaign.paper_fit``, docs/validation.md, "The calibrated
profile"): the roll spread that makes 12.7 % of the attempts on B, C, D and E miss the branch. To be
replaced by a measurement: the robot's roll (IMU or the camera's horizon) at the junction over repeated
approaches in a horizontal leg."""

SWEPT_TABLE3_UNLOADING_SHARE = 0.425
SWEPT_TABLE3_ROLL_SIGMA_DEG = 13.4
"""Fitted to Table III for the swept turn model (``python bench/fit_swept_table3.py``, docs/validation.md, "The
swept turn model"): the rubber's unloading share on a grid of campaigns, the roll's miss probability exactly on
top (q = 0.136). To be replaced by measurements: the wheel's spring-back when unloaded on Fig. 10's rig from
35.5 N to 22.2 N, and the roll at the junction as for ``TABLE3_ROLL_SIGMA_DEG``."""

PROFILES: dict[str, RobotParams] = {
    "airo-5.2": RobotParams(),
    # The derived profile plus ONE parameter fitted to Table III (issue 28 item 2), declared as such.
    "airo-5.2-table3": RobotParams(name="airo-5.2-table3", roll_misalignment_sigma_deg=TABLE3_ROLL_SIGMA_DEG),
    # The derived profile with the swept turn model instead of the two rules of thumb (issue 28 item 1).
    "airo-5.2-swept": RobotParams(name="airo-5.2-swept", swept_turn_model=True),
    # The swept model plus TWO parameters fitted to Table III (issue 28 item 2), declared as such.
    "airo-5.2-swept-table3": RobotParams(
        name="airo-5.2-swept-table3", swept_turn_model=True, rubber_unloading_share=SWEPT_TABLE3_UNLOADING_SHARE,
        roll_misalignment_sigma_deg=SWEPT_TABLE3_ROLL_SIGMA_DEG,
    ),
}
"""Built-in robot profiles by name: ``airo-5.2`` (derived, nothing fitted to Table III), ``airo-5.2-table3``
(calibrated: ``roll_misalignment_sigma_deg`` fitted, everything else derived), ``airo-5.2-swept`` (derived, the
swept turn model) and ``airo-5.2-swept-table3`` (the swept model, two parameters fitted)."""


def robot_profile(name: str) -> RobotParams:
    """The built-in profile called ``name`` (``airo-5.2``, ``airo-5.2-table3``)."""
    try:
        return PROFILES[name]
    except KeyError:
        raise unknown_name("robot profile", name, PROFILES) from None


def apply_overrides(params: RobotParams, overrides: Mapping[str, Any]) -> RobotParams:
    """A copy of ``params`` with parameters replaced by name, validated again.

    Raises :class:`ConfigError` (an :class:`UnknownNameError` for unknown names)
    with a clear message; never returns an invalid parameter set.
    """
    fields = set(RobotParams.model_fields) - {"name"}
    for key in overrides:
        if key not in fields:
            raise unknown_name("robot parameter", key, fields)
    data = params.model_dump()
    data.update(overrides)
    try:
        return RobotParams.model_validate(data)
    except ValidationError as exc:
        msgs = "; ".join(
            f"{'.'.join(str(p) for p in e['loc']) or 'robot'}: {e['msg']}" for e in exc.errors()
        )
        raise ConfigError(f"invalid robot override: {msgs}") from None


def parse_set_options(items: list[str] | None) -> dict[str, float]:
    """``["NAME=VALUE", ...]`` from ``--set`` into a dict of floats, with clear errors."""
    out: dict[str, float] = {}
    for item in items or []:
        name, value = split_assignment(item, "--set", "NAME=VALUE")
        out[name] = parse_finite(value, f"--set {name}")
    return out
