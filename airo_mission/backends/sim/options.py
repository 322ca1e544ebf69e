"""The ``sim`` backend's options (``backend: {sim: {...}}``): a light module, apart from the physics.

Registered under the entry-point group ``airo_mission.backend_options``, so
``validate`` checks a mission's simulator options without importing the
simulator; :class:`~airo_mission.backends.sim.backend.SimBackend` takes it as
its ``Options``.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from airo_mission.mission.pipe import StrictModel

__all__ = ["NoiseOptions", "FaultInjection", "FeatureOffset", "AsBuiltError", "SimOptions"]


class NoiseOptions(StrictModel):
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


class FaultInjection(StrictModel):
    """A fault the simulator injects into its sensor frames (tests, fault drills)."""

    kind: Literal["freeze", "out_of_range", "nan", "torque_spike", "comm_loss"]
    at_s: float = Field(ge=0, description="simulated time the fault starts")
    duration_s: float = Field(1e9, gt=0, description="how long it lasts")


class FeatureOffset(StrictModel):
    """One feature of the pipe file built somewhere else than mapped."""

    segment: int = Field(ge=0, le=10_000, description="index of the bend or tee in the pipe file's segments (0-based)")
    offset_m: float = Field(ge=-100, le=100, description="how much further along the pipe it really is [m]")


class AsBuiltError(StrictModel):
    """The pipe as built is not its map (issue 28 item 4): the simulator lays the true pipe, the engine keeps the map.

    True chainage of a feature = ``offset_m`` + ``scale`` x (the straights'
    mapped lengths before it) + (bends' and tees' own lengths) + its own entry
    in ``features``. A feature's own offset lengthens the straight before it
    and shortens the straight after it by the same, so the features beyond
    stay where they were. The default is the map itself.
    """

    offset_m: float = Field(0.0, ge=-100, le=100, description="datum error: every feature this much further along [m]")
    scale: float = Field(1.0, ge=0.5, le=2.0, description="true / mapped length of every straight (survey scale error)")
    features: list[FeatureOffset] = Field(default_factory=list, max_length=1000)


class SimOptions(StrictModel):
    seed: int = Field(0, ge=0, lt=2**63)
    noise: NoiseOptions = NoiseOptions()
    as_built: AsBuiltError = AsBuiltError()
    faults: list[FaultInjection] = Field(default_factory=list, max_length=100)
