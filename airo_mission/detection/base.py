"""The detector interface: sensor samples in, at most one detection out.

A detector sees what the engine sees during a T-branch approach (ψ1, ψ2, τ3,
odometry) and says when the head has lost contact with the wall. It never
knows about backends. Its parameters are a pydantic model (``Params``) so a
mission can configure it (``detector: {NAME: {...}}``) and bad values are
input errors, not tracebacks.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from typing import ClassVar

from pydantic import BaseModel, ConfigDict

from airo_mission.detection.budget import BudgetError

__all__ = ["DetectorSample", "detector_sample", "Detection", "Detector", "DetectorParams", "supports_budget"]


class DetectorParams(BaseModel):
    """Base of every detector's parameter model: unknown keys are errors."""

    model_config = ConfigDict(extra="forbid", frozen=True)


@dataclass(frozen=True, slots=True)
class DetectorSample:
    """One tick's sensor values as a detector sees them."""

    t_s: float
    psi1_deg: float
    psi2_deg: float
    tau3_nm: float
    odometry_m: float


_new_object = object.__new__
_set_sample = tuple(DetectorSample.__dict__[f].__set__ for f in ("t_s", "psi1_deg", "psi2_deg", "tau3_nm", "odometry_m"))


def detector_sample(t_s: float, psi1_deg: float, psi2_deg: float, tau3_nm: float, odometry_m: float) -> DetectorSample:
    """``DetectorSample(...)`` at half the cost, for the engine's approach tick.

    A frozen dataclass's ``__init__`` goes through ``object.__setattr__`` per
    field (~1 µs for five); this fills the slots directly. The object is the
    same: equal to the one the constructor builds, frozen to everyone after.
    """
    sample = _new_object(DetectorSample)
    t, p1, p2, tau, odo = _set_sample
    t(sample, t_s)
    p1(sample, psi1_deg)
    p2(sample, psi2_deg)
    tau(sample, tau3_nm)
    odo(sample, odometry_m)
    return sample


@dataclass(frozen=True, slots=True)
class Detection:
    """A trigger: when, where along the pipe, and how large the signal was.

    ``statistic`` is the detector's own test value (for ``moving_average`` it
    equals ``delta_psi2_deg``); ``detector`` is its registry name.
    """

    t_s: float
    distance_m: float
    delta_psi2_deg: float
    statistic: float
    detector: str

    def as_dict(self) -> dict[str, float | str]:
        return {
            "t_s": self.t_s,
            "distance_m": self.distance_m,
            "delta_psi2_deg": self.delta_psi2_deg,
            "statistic": self.statistic,
            "detector": self.detector,
        }


class Detector(abc.ABC):
    """A T-branch detector.

    Lifecycle: ``__init__(params)`` is configuration only; ``reset()`` when an
    approach starts (the engine arms the detector on entering the approach and
    resets it on every back-off); ``update(sample)`` once per tick returns a
    :class:`Detection` when it triggers, else None. After ``update`` the
    attribute ``statistic`` holds the current test value (NaN while not
    armed) and ``delta_psi2_deg`` the ψ2 change in degrees, so telemetry can
    log both every tick.
    """

    Params: ClassVar[type[BaseModel]] = DetectorParams
    #: Registry name, used in :class:`Detection` records.
    name: ClassVar[str] = "detector"
    #: This tick's test value, in the detector's own units (degrees for eq. 18,
    #: σ for the σ-scaled detectors): the ``detector_statistic`` telemetry column
    #: (NaN = not testing).
    statistic: float

    def __init__(self, params: BaseModel) -> None:
        self.params = params
        self.statistic = math.nan
        self._delta_psi2_deg: float | None = None

    @property
    def delta_psi2_deg(self) -> float:
        """This tick's change of ψ2 against the detector's reference [deg] (the ``delta_psi2_deg`` column).

        By default the statistic itself, which is right for eq. (18), whose test
        value *is* Δψ2; a detector whose statistic has other units assigns this
        attribute in ``update`` (and NaN in ``reset``).
        """
        return self.statistic if self._delta_psi2_deg is None else self._delta_psi2_deg

    @delta_psi2_deg.setter
    def delta_psi2_deg(self, value: float) -> None:
        self._delta_psi2_deg = value

    @classmethod
    def threshold_for_budget(cls, params: BaseModel, budget: float, samples: int, sigma_deg: float) -> BaseModel:
        """``params`` with the threshold whose probability of any false trigger over ``samples`` is ≤ ``budget``.

        ``samples``: what the detector sees on one approach (the arming
        window / speed / 0.05 s); ``sigma_deg``: the potentiometers' white
        noise. A detector that cannot price its false triggers this way keeps
        this default, which raises :class:`BudgetError` (a mission with
        ``false_trigger_budget`` and such a detector fails validation).
        """
        raise BudgetError(f"detector '{cls.name}' cannot set its threshold from a false-trigger budget; "
                          "give its threshold instead of false_trigger_budget")

    @abc.abstractmethod
    def reset(self) -> None:
        """Forget every sample: a new approach starts."""

    @abc.abstractmethod
    def update(self, sample: DetectorSample) -> Detection | None:
        """Feed one sample; a Detection when the junction is detected, else None."""


def supports_budget(cls: type[Detector]) -> bool:
    """Whether ``cls`` overrides :meth:`Detector.threshold_for_budget`."""
    return cls.threshold_for_budget.__func__ is not Detector.threshold_for_budget.__func__  # type: ignore[attr-defined]
