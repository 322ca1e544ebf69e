"""What ``airo-mission tune`` searches: the T-branch settings, as one declarative table.

Each :class:`Dimension` names a key of a ``tbranch`` step, its range and why,
with bounds read off the robot the mission names (speeds, torques, joint
speed: Table I and ``mission/limits.py``), so every candidate is a mission
the loader accepts. Three entries belong to ``TBranchParams`` fields that a
later version of the mission model adds (``approach_speed_mps``,
``arm_window_m``, ``false_trigger_budget``): :func:`active_dimensions` keeps
an entry only when the model has its field, so the tuner works before and
after that change. A false-trigger budget, when the model has it, is
searched *instead of* the detectors' thresholds (the step derives the
threshold from it).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from airo_mission.mission.loader import LoadedMission
from airo_mission.mission.model import TBranchParams

__all__ = [
    "BUILTIN_DETECTORS",
    "Limits",
    "Dimension",
    "SPACE",
    "active_dimensions",
    "limits_of",
    "suggest_setting",
    "Suggest",
    "omega_max_rad_s",
    "budget_detectors",
    "describe",
]

#: The detectors the tuner chooses from (airo_mission/detection, the package's entry points).
BUILTIN_DETECTORS = ("moving_average", "cusum", "sea_torque")


@dataclass(frozen=True)
class Limits:
    """The robot's limits that bound the search (from the mission's robot and safety section)."""

    max_speed_mps: float  # RobotParams.max_speed_mps (Table I)
    max_torque_nm: float  # safety.max_joint_torque_nm, itself at most Table I's continuous torque
    traverse_torque_nm: float  # the engine's overload guard in angle control (a fraction of max_torque_nm)
    joint_speed_rad_s: float  # RobotParams.joint_speed_rad_s: bounds α·ω of eq. (17)
    joint_max_deg: float  # the middle joint's range: β + α of eq. (17) must stay inside
    joint_min_deg: float
    torque_sign: float  # the sign of the mission's τ3d: the tuner changes its size, not its direction


def limits_of(loaded: LoadedMission) -> Limits:
    """The :class:`Limits` of a loaded mission (robot profile with its overrides, safety section)."""
    from airo_mission.engine.steps.tbranch import TRAVERSE_TORQUE_FRACTION

    robot, mission = loaded.robot, loaded.mission
    max_torque_nm = min(mission.safety.max_joint_torque_nm, robot.max_continuous_torque_nm)
    torque = mission.control.torque_nm
    return Limits(
        max_speed_mps=robot.max_speed_mps,
        max_torque_nm=max_torque_nm,
        traverse_torque_nm=TRAVERSE_TORQUE_FRACTION * mission.safety.max_joint_torque_nm,
        joint_speed_rad_s=robot.joint_speed_rad_s,
        joint_max_deg=robot.middle_joint_max_deg,
        joint_min_deg=robot.middle_joint_min_deg,
        torque_sign=-1.0 if torque < 0 else 1.0,
    )


Bound = float | Callable[[Limits], float]


@dataclass(frozen=True)
class Dimension:
    """One searched setting: where it goes in a ``tbranch`` step, its range and why it is searched.

    ``path`` is the key path inside the step's mapping (``("trajectory",
    "alpha_deg")``); a detector parameter's path starts with the detector's
    name. ``kind`` ``float`` samples on a grid of ``step``; ``log`` samples
    log-uniformly; ``choice`` picks one of ``choices``. ``detector``: only
    when that detector is chosen. ``requires_field``: only when
    ``TBranchParams`` has that field. ``replaces``: names of dimensions this
    one stands in for when it is active.
    """

    name: str
    path: tuple[str, ...]
    kind: Literal["float", "log", "choice"]
    why: str
    low: Bound = 0.0
    high: Bound = 0.0
    step: float | None = None
    choices: tuple[str, ...] = ()
    detector: str | None = None
    requires_field: str | None = None
    replaces: tuple[str, ...] = ()
    only_detectors: tuple[str, ...] | None = None  # only when one of these detectors is chosen
    scope: Literal["step", "mission"] = "step"

    def bounds(self, limits: Limits) -> tuple[float, float]:
        low = self.low(limits) if callable(self.low) else self.low
        high = self.high(limits) if callable(self.high) else self.high
        return float(low), float(high)


def _max_speed(limits: Limits) -> float:
    return limits.max_speed_mps


def _max_torque(limits: Limits) -> float:
    """τ3d is held when the joint switches to angle control, where |τ3| over the engine's overload guard
    (``TRAVERSE_TORQUE_FRACTION`` of the safety limit) aborts the attempt: stay 10% under it."""
    return min(limits.max_torque_nm, 0.9 * limits.traverse_torque_nm)


def _max_alpha(limits: Limits) -> float:
    """θ3 of eq. (17) spans [β − α, β + α]: with β up to 30° and down to 0°, both ends inside the joint's range."""
    return min(55.0, limits.joint_max_deg - 30.0, -limits.joint_min_deg)


#: The search space. Order matters: it is the order of Optuna's suggestions (and so of determinism).
SPACE: tuple[Dimension, ...] = (
    Dimension("detector", ("detector",), "choice", "which built-in detector watches ψ2 (and ψ1)",
              choices=BUILTIN_DETECTORS),
    Dimension("moving_average.threshold_deg", ("moving_average", "threshold_deg"), "float",
              "Δψ2 step that triggers (eq. 18): lower is earlier but falser", 0.3, 3.0, 0.05,
              detector="moving_average"),
    Dimension("cusum.threshold_sigma", ("cusum", "threshold_sigma"), "float",
              "CUSUM decision level h in σ of ψ2", 1.5, 12.0, 0.1, detector="cusum"),
    Dimension("sea_torque.threshold_sigma", ("sea_torque", "threshold_sigma"), "float",
              "matched-filter level of the fused ψ1/ψ2 statistic in σ", 2.0, 12.0, 0.1,
              detector="sea_torque"),
    # needs arm_window_m (searched whenever the model has it) and a detector that can price a budget:
    # for those detectors it stands in for their threshold, the others keep theirs
    Dimension("false_trigger_budget", ("false_trigger_budget",), "log",
              "false triggers allowed per approach; the step sets the threshold from it", 0.001, 0.1,
              requires_field="false_trigger_budget",
              replaces=("moving_average.threshold_deg", "cusum.threshold_sigma", "sea_torque.threshold_sigma")),
    # τ3d is the mission's control.torque_nm: the simulator computes the straight-pipe posture and the
    # wheels' pressing force (eq. 10, hence the traverse's traction) from it; a tbranch step that sets
    # its own torque_nm gets the same value, so the engine commands what the plant assumes.
    Dimension("torque_nm", ("control", "torque_nm"), "float",
              "|τ3d| (sign kept): presses the wheels on the wall; under the traverse overload guard",
              0.2, _max_torque, 0.05, scope="mission"),
    Dimension("alpha_deg", ("trajectory", "alpha_deg"), "float", "α of eq. (17): the bend's amplitude",
              20.0, _max_alpha, 0.5),
    Dimension("beta_deg", ("trajectory", "beta_deg"), "float", "β of eq. (17): the bend's offset",
              0.0, 30.0, 0.5),
    # ω is searched as a fraction of the fastest ω the joint can follow at this α (α·ω ≤ joint speed).
    Dimension("omega_rad_s", ("trajectory", "omega_rad_s"), "float",
              "ω of eq. (17) as a fraction of joint_speed / α (Table I's joint speed)", 0.25, 1.0, 0.01),
    Dimension("speed_mps", ("speed_mps",), "float", "wheel speed of the T-branch step (approach and traverse)",
              0.02, _max_speed, 0.005),
    Dimension("approach_speed_mps", ("approach_speed_mps",), "float",
              "speed inside the arming window around the junction", 0.01, _max_speed, 0.005,
              requires_field="approach_speed_mps"),
    Dimension("arm_window_m", ("arm_window_m",), "float",
              "half-width of the window around the junction's expected position where the detector is armed",
              0.02, 0.3, 0.01, requires_field="arm_window_m"),
    Dimension("backoff_m", ("retry", "backoff_m"), "float", "reverse this far after a failed attempt",
              0.1, 0.6, 0.01),
    # the approach's reach past the mapped edge: the engine's window already covers the odometry
    # tolerance there (engine/search_window.py), so this trades a later missed_junction against
    # a longer search when the detector stays quiet (issue 26 item 1)
    Dimension("search_m", ("search_m",), "float",
              "how far past the tee's mapped edge (or the arming point) the approach searches for the junction",
              0.3, 1.5, 0.05),  # from 0.3: the paper starts 0.2-0.3 m before the junction, validate wants it reached
)


def _replaced_names(kept: Sequence[Dimension]) -> set[str]:
    """The names of the kept dimensions that another kept one ``replaces`` for the target's detector.

    Apart from :func:`active_dimensions` to keep its complexity under the project's bound (issue 24).
    """
    by_name = {d.name: d for d in kept}
    replaced: set[str] = set()
    for d in kept:
        for name in d.replaces:
            target = by_name.get(name)
            if target is not None and (d.only_detectors is None or target.detector in d.only_detectors):
                replaced.add(name)
    return replaced


def active_dimensions(
    fields: Collection[str] | None = None,
    space: tuple[Dimension, ...] = SPACE,
    budget_capable: Collection[str] | None = None,
) -> tuple[Dimension, ...]:
    """The dimensions usable with a mission model whose ``TBranchParams`` has ``fields``.

    ``fields`` defaults to today's ``TBranchParams.model_fields``. An entry
    whose field is missing is dropped; an active entry drops the ones it
    ``replaces`` among the detectors it applies to (``budget_capable``,
    default :func:`budget_detectors`); with none, it is dropped itself.
    """
    have = set(TBranchParams.model_fields if fields is None else fields)
    pricing = budget_detectors() if budget_capable is None else tuple(budget_capable)
    kept = []
    for d in space:
        if d.requires_field is not None and d.requires_field not in have:
            continue
        if d.replaces:  # the budget: only for the detectors that can set their threshold from it
            d = dataclasses.replace(d, only_detectors=pricing)
        kept.append(d)
    replaced = _replaced_names(kept)
    return tuple(d for d in kept if d.name not in replaced and d.only_detectors != ())


def budget_detectors() -> tuple[str, ...]:
    """The built-in detectors that can set their threshold from a false-trigger budget (none before that lands)."""
    try:
        from airo_mission.detection import base
    except ImportError:  # pragma: no cover
        return ()
    supports = getattr(base, "supports_budget", None)
    if supports is None:
        return ()
    from airo_mission.registry import DETECTORS, Registry

    registry = Registry(DETECTORS, "detector")
    return tuple(name for name in BUILTIN_DETECTORS if name in registry and supports(registry.get(name)))


def omega_max_rad_s(alpha_deg: float, limits: Limits) -> float:
    """The fastest ω of eq. (17) the joint follows at amplitude α: α·ω ≤ joint speed, and ω ≤ 10 (the model)."""
    return min(10.0, limits.joint_speed_rad_s / math.radians(alpha_deg))


def _on_grid(value: float, step: float | None) -> float:
    if step is None:
        return float(f"{value:.4g}")
    decimals = max(0, -math.floor(math.log10(step)) + 1)
    return round(round(value / step) * step, decimals)


#: ``suggest(name, kind, low, high, step, choices)``: Optuna's trial methods behind one call (tests use a fake).
Suggest = Callable[[str, str, float, float, float | None, tuple[str, ...]], Any]


def suggest_setting(suggest: Suggest, limits: Limits, dims: tuple[Dimension, ...]) -> dict[str, Any]:
    """One candidate: ``{dimension name: value}`` in the mission's units (τ3d signed, ω in rad/s).

    Only the chosen detector's threshold is suggested (Optuna's
    define-by-run: a conditional parameter). Values sit on each dimension's
    grid, so the written mission has short numbers.
    """
    setting: dict[str, Any] = {}
    detector = None
    for dim in dims:
        if dim.detector is not None and dim.detector != detector:
            continue
        if dim.only_detectors is not None and detector not in dim.only_detectors:
            continue
        low, high = dim.bounds(limits)
        if dim.kind == "choice":
            value = suggest(dim.name, "choice", 0.0, 0.0, None, dim.choices)
            if dim.name == "detector":
                detector = value
        else:
            value = float(suggest(dim.name, dim.kind, low, high, dim.step, ()))
        if dim.name == "torque_nm":
            value = limits.torque_sign * value
        elif dim.name == "omega_rad_s":
            # floor onto the 0.01 grid so α·ω never rounds above the joint speed
            omega_max = omega_max_rad_s(float(setting.get("alpha_deg", 35.0)), limits)
            value = math.floor(value * omega_max * 100.0) / 100.0
        elif dim.kind != "choice":
            value = _on_grid(value, dim.step)
        setting[dim.name] = value
    return setting


def describe(setting: Mapping[str, Any]) -> str:
    """A short one-line form of a setting, for progress lines and tables."""
    return ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in setting.items())
