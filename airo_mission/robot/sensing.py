"""The SEA sensing chain of the middle joint (eqs 1-4), used by every backend.

Potentiometer 1 reads the motor side through gear ratio R1, potentiometer 2
the joint side through R2; the polyurethane spring's twist times Ke is the
joint torque. Backends report ψ1 and ψ2 only; everything else comes from here.
"""

from __future__ import annotations

from airo_mission.robot.params import RobotParams

__all__ = ["theta3in_deg", "theta3_deg", "spring_twist_deg", "tau3_nm", "psi1_for", "psi2_for", "SensingChain"]


def theta3in_deg(psi1_deg: float, params: RobotParams) -> float:
    """Motor-side joint angle θ3in = ψ1 / R1 (eq. 1)."""
    return psi1_deg / params.pot1_gear_ratio


def theta3_deg(psi2_deg: float, params: RobotParams) -> float:
    """True middle joint angle θ3 = ψ2 / R2 (eq. 2)."""
    return psi2_deg / params.pot2_gear_ratio


def spring_twist_deg(psi1_deg: float, psi2_deg: float, params: RobotParams) -> float:
    """Twist of the rubber spring Δθe = θ3in − θ3 (eq. 3)."""
    return theta3in_deg(psi1_deg, params) - theta3_deg(psi2_deg, params)


def tau3_nm(psi1_deg: float, psi2_deg: float, params: RobotParams) -> float:
    """Middle joint torque τ3 = Ke·Δθe (eq. 4)."""
    return params.sea_stiffness_nm_per_deg * spring_twist_deg(psi1_deg, psi2_deg, params)


def psi1_for(theta3in: float, params: RobotParams) -> float:
    """Potentiometer-1 reading for a motor-side angle θ3in [deg] (inverse of eq. 1)."""
    return theta3in * params.pot1_gear_ratio


def psi2_for(theta3: float, params: RobotParams) -> float:
    """Potentiometer-2 reading for a joint angle θ3 [deg] (inverse of eq. 2)."""
    return theta3 * params.pot2_gear_ratio


class SensingChain:
    """Eqs 1-4 for one robot with the gains hoisted, for the 50 ms tick (one call, no lookups).

    ``derive(ψ1, ψ2)`` returns (θ3in, θ3, τ3) exactly as :func:`theta3in_deg`,
    :func:`theta3_deg` and :func:`tau3_nm` compute them.
    """

    __slots__ = ("_inv_r1", "_inv_r2", "_ke")

    def __init__(self, params: RobotParams) -> None:
        self._inv_r1 = 1.0 / params.pot1_gear_ratio
        self._inv_r2 = 1.0 / params.pot2_gear_ratio
        self._ke = params.sea_stiffness_nm_per_deg

    def derive(self, psi1_deg: float, psi2_deg: float) -> tuple[float, float, float]:
        theta3in = psi1_deg * self._inv_r1  # eq. (1)
        theta3 = psi2_deg * self._inv_r2  # eq. (2)
        return theta3in, theta3, self._ke * (theta3in - theta3)  # eqs (3), (4)
