"""Backend options of a mission file: ``sim``, ``can``, ``replay`` or a plugin's, as pydantic models.

Split from :mod:`.model` (the mission itself); re-exported there.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from airo_mission.mission.pipe import StrictModel

__all__ = ["NoiseOptions", "FaultInjection", "SimOptions", "CanOptions", "ReplayOptions", "BackendSpec"]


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


class SimOptions(StrictModel):
    seed: int = Field(0, ge=0, lt=2**63)
    noise: NoiseOptions = NoiseOptions()
    faults: list[FaultInjection] = Field(default_factory=list, max_length=100)


class CanOptions(StrictModel):
    """Bus settings; absent ones come from python-can's own configuration."""

    interface: str | None = Field(None, min_length=1, max_length=64)
    channel: str | None = Field(None, min_length=1, max_length=256)
    bitrate: int | None = Field(None, gt=0, le=8_000_000)


class ReplayOptions(StrictModel):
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
