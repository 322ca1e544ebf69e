"""Where every constant of the derived AIRo-5.2 profile comes from (issue 28, item 1).

Each :class:`~airo_mission.robot.params.RobotParams` field, and each input of a
simulated Table III course that is not a robot parameter (approach speed,
J's wall), carries one provenance:

* ``paper``: a table, figure or equation of the AIRo-5.2 paper (the source
  named);
* ``derived``: computed from paper values by this project (the derivation named);
* ``literature``: a handbook or literature value, with its reference;
* ``fitted``: fitted to Table III (docs/simulator.md, "Fitted parameters");
* ``unknown``: the paper does not state it; the value is this project's
  choice, with a declared range ``[low, high]`` over which Table III is
  predicted as a band (``bench/bench_fidelity.py``).

A test checks that every ``RobotParams`` field has an entry and that every
unknown's default lies inside its range; ``docs/simulator.md``,
"Provenance of the default profile", is this table in prose.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = ["Provenance", "PROVENANCE", "COURSE_INPUTS", "COURSE_INPUT_DEFAULTS", "unknowns", "provenance_of"]

Kind = Literal["paper", "derived", "literature", "fitted", "unknown"]


@dataclass(frozen=True)
class Provenance:
    kind: Kind
    source: str
    low: float | None = None
    """For an unknown: the low end of its declared range."""
    high: float | None = None

    def __post_init__(self) -> None:
        if (self.kind == "unknown") != (self.low is not None and self.high is not None):
            raise ValueError("an unknown needs a range, and only an unknown has one")
        if self.low is not None and self.high is not None and self.low > self.high:
            raise ValueError("range low above high")

    def text(self) -> str:
        if self.kind == "unknown":
            return f"unknown: range [{self.low:g}, {self.high:g}]; {self.source}"
        return f"{self.kind}: {self.source}"


def _paper(source: str) -> Provenance:
    return Provenance("paper", source)


PROVENANCE: dict[str, Provenance] = {
    "pipe_diameter_min_m": _paper("Table I, adaptive inner diameter 4 in"),
    "pipe_diameter_max_m": _paper("Table I, adaptive inner diameter 5 in"),
    "wheel_radius_m": _paper("Table II, Rw"),
    "sphere_wheel_radius_m": _paper("Table II, Rr"),
    "wheel_pair_width_m": _paper("Table II, W"),
    "link1_length_m": _paper("Table II, L1"),
    "link2_length_m": _paper("Table II, L2"),
    "link3_length_m": _paper("Table II, L3"),
    "link4_length_m": _paper("Table II, L4"),
    "link1_cog_m": _paper("Table II, Lg1"),
    "link2_cog_m": _paper("Table II, Lg2"),
    "link3_cog_m": _paper("Table II, Lg3"),
    "link4_cog_m": _paper("Table II, Lg4 (CAD)"),
    "link1_mass_kg": _paper("Table II, M1"),
    "link2_mass_kg": _paper("Table II, M2"),
    "link3_mass_kg": _paper("Table II, M3"),
    "link4_mass_kg": _paper("Table II, M4"),
    "link4_inertia_kg_m2": _paper("Table II, I4 (CAD)"),
    "head_joint_damping_nms_per_rad": _paper("section III-B, D6 = 0.1 Nms/rad (printed as D_cr6)"),
    "spring_stiffness_nm_per_deg": _paper("Table II, K"),
    "spring_natural_angle_deg": _paper("Table II, Θnat4"),
    "spring_linear_min_deg": _paper("section III-B, linear from 9°"),
    "spring_linear_max_deg": _paper("section III-B, usable angular range 103°"),
    "passive_joint_min_deg": _paper("section III-B, joints from 9°"),
    "passive_joint_max_deg": _paper("section III-B, to 85°"),
    "sea_stiffness_nm_per_deg": _paper("section IV-B, Ke = 0.32 Nm/deg for AIRo-5.2"),
    "pot1_gear_ratio": _paper("eq. (1), R1"),
    "pot2_gear_ratio": _paper("eq. (2), R2"),
    "middle_joint_min_deg": Provenance("unknown", "mechanical stop of θ3, not stated", -100.0, -80.0),
    "middle_joint_max_deg": Provenance("unknown", "mechanical stop of θ3, not stated", 80.0, 100.0),
    "rubber_ref_force_n": _paper("Fig. 10, 50 N at 2 mm (the gauge's range)"),
    "rubber_ref_deflection_m": _paper("Fig. 10, 2 mm"),
    "rubber_exponent": Provenance(
        "derived", "F = a·d^p through Fig. 10's point, p fitted to the paper's 0.34 mm for 35.5 → 22.2 N (PHYSICS.md)"
    ),
    "max_speed_mps": _paper("Table I, max. moving speed"),
    "joint_speed_rad_s": _paper("Table I, joint angular speed 1.43 rad/s"),
    "max_continuous_torque_nm": _paper("Table I, max. continuous joint torque"),
    "peak_torque_nm": _paper("Table I, peak joint torque"),
    "max_continuous_traction_n": _paper("Table I, max. continuous traction force"),
    "peak_traction_n": _paper("Table I, peak traction force"),
    "total_mass_kg": _paper("Table I, total weight without cable"),
    "wheel_wall_friction_coefficient": Provenance(
        "literature",
        "NBR rubber on steel/PVC, dry: μ 0.5-0.8 (e.g. Engineering ToolBox, 'Friction coefficients'; "
        "Persson, Sliding Friction, 2000); the paper states none",
    ),
    "sphere_friction_ratio": Provenance(
        "unknown", "hand-cast silicone (section II) sliding on the wall, per the NBR wheels' μ: silicone rubber on "
        "steel/PVC is 0.4-1 against NBR's 0.5-0.8 (e.g. Engineering ToolBox, 'Friction coefficients'); its "
        "spread is drawn independently of the wheels'", 0.67, 1.67,
    ),
    "corner_friction_ratio": Provenance(
        "unknown", "aluminium/ABS link body (section II) on the tee's corner, per the wheels' μ: 0.3-0.8 dry on "
        "steel or PVC (Engineering ToolBox); drawn independently of the wheels'", 0.5, 1.33,
    ),
    "roll_misalignment_sigma_deg": Provenance(
        "fitted", "0 in the derived profile (the operator aligns the posture by the camera, section V); "
        "airo-5.2-table3 fits 13.1° to Table III (docs/validation.md, 'The calibrated profile')",
    ),
    "rubber_unloading_share": Provenance(
        "fitted", "1 in the derived profiles (Fig. 10 is a loading curve; its spring-back is used as measured); "
        "airo-5.2-swept-table3 fits 0.425 to Table III (docs/validation.md, 'The swept turn model'). To be replaced "
        "by unloading the wheel on Fig. 10's rig from 35.5 N to 22.2 N and measuring the spring-back within 0.2 s",
    ),
    "traverse_corner_resistance_n": Provenance("fitted", "0 N: the derived contact forces alone (docs/simulator.md)"),
    "turn_window_diameter_fraction": Provenance(
        "unknown", "rule of thumb: the turn must start before the head's centre passes the exit leg's axis (Dp/2)",
        0.4, 0.6,
    ),
    "release_travel_sphere_fraction": Provenance(
        "unknown", "rule of thumb: the rigid sphere rolls over the edge for Rr; the hand-cast silicone's compliance "
        "(section II) is not stated", 0.8, 1.2,
    ),
    "swept_turn_model": Provenance(
        "derived", "model choice: false keeps the two rules of thumb above; true derives the release from link "
        "4 turning about the head joint while the sphere rolls over the edge and the late turn from the front "
        "pair's swept path under eq. (17) (docs/simulator.md, 'The swept turn model')",
    ),
    "sphere_edge_indentation_m": Provenance(
        "unknown", "the hand-cast silicone's hardness (section II) is not stated; 0 is the rigid sphere, 2.5 mm "
        "this project's estimate for a soft silicone on a sharp edge at the head's 20-36 N (swept model only)",
        0.0, 0.0025,
    ),
    "gravity_preload_fraction": Provenance(
        "unknown", "rule of thumb: half the weight of links 1-2 across the pipe on the p3 wheel", 0.25, 0.75,
    ),
    "firmware_torque_kp": Provenance("unknown", "eq. (16) gives the PI law, not Kτp", 20.0, 80.0),
    "firmware_torque_ki": Provenance("unknown", "eq. (16) gives the PI law, not Kτi", 200.0, 800.0),
    "firmware_angle_kp": Provenance("unknown", "eq. (14) gives the PID law, not Kp", 5.0, 20.0),
    "firmware_angle_ki": Provenance("unknown", "eq. (14) gives the PID law, not Ki", 12.5, 50.0),
}
"""Provenance of every RobotParams field (``name`` aside)."""

COURSE_INPUTS: dict[str, Provenance] = {
    "approach_speed_mps": Provenance(
        "unknown", "the paper states the maximum speed (0.08 m/s, Table I), not the speed of the experiments; "
        "the course missions drive at 0.05", 0.03, 0.08,
    ),
    "j_wall_in_front": Provenance(
        "unknown", "0 = no wall (J enters the branch from the main line, section IV-D's list); 1 = a wall "
        "(section IV-D's 'courses with a wall in front ... (J)'); the course file has 0", 0.0, 1.0,
    ),
    "psi2_sigma_deg": Provenance(
        "derived", "white noise fitted to '0.8° is acceptable, lower triggers on noise' (PHYSICS.md, "
        "'Sensing and noise'), a noise option",
    ),
    "wall_friction_sigma_ln": Provenance("fitted", "spread of μ between attempts, 0.3 (docs/simulator.md)"),
}
"""Inputs of a simulated course that are not robot parameters (mission, course file, noise options)."""

#: defaults of the course inputs that are unknowns (the course missions' values)
COURSE_INPUT_DEFAULTS: dict[str, float] = {"approach_speed_mps": 0.05, "j_wall_in_front": 0.0}


def provenance_of(name: str) -> Provenance:
    if name in PROVENANCE:
        return PROVENANCE[name]
    return COURSE_INPUTS[name]


def unknowns(include_course_inputs: bool = True) -> dict[str, Provenance]:
    """The declared unknowns by name (robot fields first, then course inputs)."""
    out = {k: v for k, v in PROVENANCE.items() if v.kind == "unknown"}
    if include_course_inputs:
        out.update({k: v for k, v in COURSE_INPUTS.items() if v.kind == "unknown"})
    return out
