"""Where a map-aware T-branch step arms its detector, how fast it goes there, and the threshold it sets.

With ``arm_window_m`` the step knows from the pipe map (mission/chainage.py)
where the head should reach the tee's edge in odometry, and arms the detector
only within ± (``arm_window_m`` + the odometry tolerance) of it: the
tolerance (:func:`~airo_mission.mission.chainage.odometry_tolerance_m`,
2 cm + 2 % of the distance driven) covers what the simulator's wheel slip
(1 % per forward drive, 2 % reversing, clipped at 3σ) and the head's placement
can put between odometry and chainage. Each back-off drives the distance
twice more (back, then forward again), so a retry's window is wider by the
tolerance of that extra distance. Outside the window no sample reaches the
detector: a false trigger on the straight before the tee cannot happen, and
the detector's threshold can be set for the few samples it does see
(``false_trigger_budget``, :mod:`airo_mission.detection.budget`).
"""

from __future__ import annotations

from dataclasses import dataclass

from pydantic import BaseModel

from airo_mission.detection.base import Detector
from airo_mission.detection.budget import BudgetError, armed_samples
from airo_mission.errors import ConfigError
from airo_mission.mission.chainage import odometry_tolerance_m
from airo_mission.mission.model import Mission, NoiseOptions, SimOptions

__all__ = ["ArmWindow", "arm_window", "noise_sigma_deg", "budget_params"]


@dataclass(frozen=True, slots=True)
class ArmWindow:
    """The odometry range in which the detector is armed, around the edge the map expects."""

    start_m: float
    end_m: float
    edge_m: float

    @property
    def length_m(self) -> float:
        return self.end_m - self.start_m

    def as_event(self) -> dict[str, float]:
        return {"window_start_m": self.start_m, "window_end_m": self.end_m, "expected_edge_m": self.edge_m}


def arm_window(half_width_m: float, edge_m: float, chainage_m: float, extra_driven_m: float = 0.0) -> ArmWindow:
    """± (``half_width_m`` + tolerance) around ``edge_m`` (odometry of the edge, ``chainage_m`` along the pipe).

    ``extra_driven_m``: distance driven in this step beyond the straight run
    to the tee (2 × every back-off so far), which the odometry may drift over too.
    """
    half = half_width_m + odometry_tolerance_m(chainage_m + extra_driven_m)
    return ArmWindow(edge_m - half, edge_m + half, edge_m)


def noise_sigma_deg(mission: Mission) -> float:
    """σ of ψ2 the budget is priced with: the sim backend's noise, else the default (0.25°, PHYSICS.md)."""
    options = mission.backend.options  # the simulator's options carry its noise; another backend's do not
    noise = options.noise if isinstance(options, SimOptions) else NoiseOptions()
    return float(noise.psi2_sigma_deg)


def budget_params(
    cls: type[Detector], params: BaseModel, budget: float, window: ArmWindow, speed_mps: float, sigma_deg: float,
    where: str,
) -> BaseModel:
    """``params`` with the detector's threshold for ``budget`` false triggers per approach across ``window``."""
    try:
        return cls.threshold_for_budget(params, budget, armed_samples(window.length_m, speed_mps), sigma_deg)
    except BudgetError as exc:
        raise ConfigError(f"{where}: {exc}") from None
