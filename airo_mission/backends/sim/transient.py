"""The contact-loss response as a report: n3(t), Δθ3 and Δψ2 (the ``transient`` command's core).

Follows section III-B of the paper: n3(t) from the partial model (eqs 9-11)
with τ3 held at τ3d, the drop between t = 0 and t = 0.2 s turned into rubber
restoration (stiffening law, Fig. 10) at both of link 3's wheels and into
Δθ3 by eq. (12) (acos changes adding), Δψ2 = R2·Δθ3 (eq. 2).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from airo_mission.backends.sim.contact_loss import ContactLossInputs, ContactLossModel
from airo_mission.backends.sim.rubber import Eq12Reading, joint_angle_change_deg, restoration_m
from airo_mission.robot.params import RobotParams

__all__ = ["transient_report", "DETECTION_TIME_S", "MODEL_PARAMS"]

DETECTION_TIME_S = 0.2
"""The paper's detection horizon: the drop from t = 0 to 0.2 s sets the joint angle change."""

MODEL_PARAMS = (
    "spring_stiffness_nm_per_deg",
    "spring_natural_angle_deg",
    "head_joint_damping_nms_per_rad",
    "link4_inertia_kg_m2",
    "link4_mass_kg",
    "link4_cog_m",
    "link3_mass_kg",
    "link3_cog_m",
    "link3_length_m",
    "rubber_ref_force_n",
    "rubber_ref_deflection_m",
    "rubber_exponent",
    "pot2_gear_ratio",
)


def transient_report(
    robot: RobotParams,
    inputs: ContactLossInputs | None = None,
    *,
    t_end_s: float = 1.0,
    dt_s: float = 1e-3,
    eq12: Eq12Reading = "adding",
) -> dict[str, Any]:
    """n3(t) on a grid plus the paper's summary numbers, as a JSON-ready dict."""
    inp = inputs or ContactLossInputs()
    model = ContactLossModel(robot, inp)
    ts = np.arange(0.0, t_end_s + dt_s / 2, dt_s)
    n3 = model.n3(ts)
    n0 = float(n3[0])
    n02 = float(model.n3(DETECTION_TIME_S))
    d = restoration_m(n0, max(n02, 0.0), robot)
    dth = joint_angle_change_deg(d, d, robot, eq12)
    params: dict[str, Any] = {name: getattr(robot, name) for name in MODEL_PARAMS}
    params.update(
        gamma_deg=inp.gamma_deg,
        gravity_scale=inp.gravity_scale,
        torque_nm=inp.torque_nm,
        reading=inp.reading,
        traction_sign=inp.traction_sign,
        eq12=eq12,
    )
    return {
        "t_s": [round(float(t), 6) for t in ts],
        "n3_N": [round(float(v), 6) for v in n3],
        "n3_initial_N": n0,
        "n3_at_0_2s_N": n02,
        "n3_final_N": float(n3[-1]),
        "n3_settled_N": model.n3_final_n,
        "restoration_mm": d * 1e3,
        "delta_theta3_deg": dth,
        "delta_psi2_deg": dth * robot.pot2_gear_ratio,
        "params": params,
    }
